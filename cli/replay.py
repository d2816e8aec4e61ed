"""``flightlog replay LOG``: the controller driven open-loop by a recording."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.common import add_import_options, add_param_options, controller_params, import_options
from flightlog.fileio import ensure_not_input
from flightlog.replay import replay
from flightlog.trace_io import write_trace


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``replay`` parser."""
    p = sub.add_parser(
        "replay",
        help="replay a log through the controller (open loop)",
        description=(
            "Feed a recorded log (MCAP, ROS 1 bag, ROS 2 bag, CSV, PX4 ULog) to the "
            "deployment controller and print the detected events: launch (gamma_mu), "
            "free-fall intervals (gamma_a) and recovery (gamma_R)."
        ),
    )
    p.add_argument("log", type=Path, help="the log file or ROS 2 bag directory")
    p.add_argument("--out", type=Path, help="write the Trace here (.csv or .parquet)")
    p.add_argument("--rate", type=float, help="controller rate [Hz] (default: tick on IMU samples)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_import_options(p)
    add_param_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``replay``."""
    params = controller_params(args)
    if args.out is not None:
        ensure_not_input(args.out, [args.log])
    result = replay(args.log, params, import_options(args, sys.stderr.isatty()), rate=args.rate)
    if args.out is not None:
        write_trace(result.trace, args.out)
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"{summary['source']} ({summary['format']}): {summary['samples']} ticks, "
        f"{summary['duration_s']:.2f} s, variant {summary['variant']}, scaling {summary['scaling']}"
    )
    print(result.trace.events.summary())
    for w in summary["warnings"]:
        print(f"warning: {w}")
    if args.out is not None:
        print(f"trace written to {args.out}")
    return 0
