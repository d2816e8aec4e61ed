"""``flightlog info LOG``: streams, rates, gaps, conversions and warnings of a log."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.common import (
    add_import_options,
    add_window_options,
    checked_inputs,
    import_options,
    loading,
)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``info`` parser."""
    p = sub.add_parser(
        "info",
        help="what is in a log: streams, every topic, events, rates, gaps, conversions, warnings",
        description=(
            "Import a log (MCAP, ROS 1 bag, ROS 2 bag, CSV, PX4 ULog, ArduPilot DataFlash, "
            "MAVLink tlog) and print the "
            "streams flightlog takes from it (source topic, sample counts, rates with the "
            "median and min/max time step, duration, gaps, column units), every topic of "
            "the file like 'ros2 bag info' or 'mcap info' (type, message count as the "
            "format's own library counts it, rate, time span, the role it feeds), the log's "
            "events (mode changes, logged messages), the frame and unit conversions applied, "
            "the warnings (including the gravity self-test and how sure it is), the time "
            "source and start time. --json prints all of it, every event and gap included."
        ),
    )
    p.add_argument("log", type=Path, help="the log file or ROS 2 bag directory")
    p.add_argument("--json", action="store_true", help="print the full summary as JSON")
    add_import_options(p)
    add_window_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``info``."""
    with loading():
        from flightlog.importers import open_log  # pandas: when a log is read
        from flightlog.run.info import describe, format_text, render_rich

    checked_inputs(args, [args.log])
    log = open_log(args.log, import_options(args, sys.stderr.isatty()))
    info = describe(log)
    if args.json:
        print(json.dumps(info, indent=2))
    elif sys.stdout.isatty():
        from rich.console import Console

        render_rich(info, Console())
    else:
        print(format_text(info))
    return 0
