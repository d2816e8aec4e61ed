"""What a log is and what it shows, before any file format or controller run.

- :mod:`.types` -- the canonical :class:`FlightLog` every importer produces and every writer
  takes, with its streams, events and metadata;
- :mod:`.align` -- the streams on the controller clock, causally, gaps reported;
- :mod:`.window` -- a time window (``--start`` / ``--end``);
- :mod:`.attitude` -- attitude from an IMU alone;
- :mod:`.verdict` -- what the log shows: a throw, a drop, a powered flight, ...;
- :mod:`.anomalies` -- what only the log can show (an attitude that turns faster than its gyro);
- :mod:`.provenance` -- which controller flew a simulated log;
- :mod:`.synthetic` -- kinematic synthetic throws;
- :mod:`.notebook` -- text and HTML views of a log for a terminal or a notebook.
"""
