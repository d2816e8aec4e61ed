"""The controller run over a log, and what the run leaves.

- :mod:`.replay` -- open-loop replay: a recorded log drives the controller;
- :mod:`.seeded` -- a closed-loop simulation seeded from a recorded throw;
- :mod:`.to_log` -- a simulated throw as a log that replays like a recorded one;
- :mod:`.outcome` -- what a run came to, in the same fields everywhere;
- :mod:`.info` -- the facts behind ``flightlog info`` (a log, and its replay);
- :mod:`.sensitivity` -- how a throw's outcome depends on the hardware;
- :mod:`.trace_io` and :mod:`.trace_mcap` -- Traces written and read (CSV, Parquet, MCAP);
- :mod:`.golden` -- golden-log regression.
"""
