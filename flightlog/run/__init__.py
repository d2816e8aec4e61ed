"""The controller run over a log, and what the run leaves.

- :mod:`flightlog.run.replay` -- open-loop replay: a recorded log drives the controller;
- :mod:`flightlog.run.seeded` -- a closed-loop simulation seeded from a recorded throw;
- :mod:`flightlog.run.to_log` -- a simulated throw as a log that replays like a recorded one;
- :mod:`flightlog.run.outcome` -- what a run came to, in the same fields everywhere;
- :mod:`flightlog.run.info` -- the facts behind ``flightlog info`` (a log, and its replay);
- :mod:`flightlog.run.sensitivity` -- how a throw's outcome depends on the hardware;
- :mod:`flightlog.run.trace_io` and :mod:`flightlog.run.trace_mcap` -- Traces written and read (CSV, Parquet, MCAP);
- :mod:`flightlog.run.golden` -- golden-log regression.
"""
