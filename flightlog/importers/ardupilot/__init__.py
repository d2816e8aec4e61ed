"""ArduPilot logs: DataFlash (binary ``.bin`` and text ``.log``) and MAVLink telemetry (``.tlog``).

- :mod:`.importer` -- the registered DataFlash importer (``IMPORTER``);
- :mod:`.dataflash` -- records to typed columns, with :mod:`.dataflash_bin` and
  :mod:`.dataflash_text` for the two encodings;
- :mod:`.streams` -- DataFlash messages to canonical streams;
- :mod:`.tlog` -- the registered tlog importer (``IMPORTER``), with :mod:`.tlog_scan` reading
  the file through pymavlink;
- :mod:`.common` -- what both kinds share: vehicles, modes, motors, events.
"""
