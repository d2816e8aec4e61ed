"""What a log is and what it shows, before any file format or controller run.

- :mod:`flightlog.log.types` -- the canonical :class:`FlightLog` every importer produces and every writer
  takes, with its streams, events and metadata;
- :mod:`flightlog.log.align` -- the streams on the controller clock, causally, gaps reported;
- :mod:`flightlog.log.window` -- a time window (``--start`` / ``--end``);
- :mod:`flightlog.log.attitude` -- attitude from an IMU alone;
- :mod:`flightlog.log.verdict` -- what the log shows: a throw, a drop, a powered flight, ...;
- :mod:`flightlog.log.anomalies` -- what only the log can show (an attitude that turns faster than its gyro);
- :mod:`flightlog.log.provenance` -- which controller flew a simulated log;
- :mod:`flightlog.log.synthetic` -- kinematic synthetic throws;
- :mod:`flightlog.log.notebook` -- text and HTML views of a log for a terminal or a notebook.
"""
