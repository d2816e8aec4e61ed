"""``flightlog replay LOG``: the controller driven open-loop by a recording."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cli.common import add_import_options, add_param_options, controller_params, import_options
from flightlog.fileio import ensure_not_input
from flightlog.replay import ReplayResult, replay
from flightlog.report.sources import check_output_dir, replay_run
from flightlog.trace_io import write_trace
from flightlog.views import write_views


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
    p.add_argument("--report", type=Path, metavar="DIR", help="write the figure report into DIR")
    p.add_argument(
        "--force", action="store_true", help="replace an existing non-empty --report DIR"
    )
    p.add_argument("--rerun", type=Path, metavar="FILE.rrd", help="write a rerun recording")
    add_import_options(p)
    add_param_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``replay``."""
    params = controller_params(args)
    for out in (args.out, args.report, args.rerun):
        if out is not None:
            ensure_not_input(out, [args.log])
    if args.report is not None:
        check_output_dir(args.report, args.force)  # refuse before the replay, not after
    result = replay(args.log, params, import_options(args, sys.stderr.isatty()), rate=args.rate)
    if args.out is not None:
        write_trace(result.trace, args.out)
    summary = result.summary()
    summary.update(_write_views(args, result))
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
    if args.report is not None:
        print(f"report written to {summary['report']}")
    if args.rerun is not None:
        print(f"rerun recording written to {summary['rerun']}")
    return 0


def _write_views(args: argparse.Namespace, result: ReplayResult) -> dict[str, str]:
    """The ``--report`` directory and ``--rerun`` file, when asked for; their paths."""
    if args.report is None and args.rerun is None:
        return {}
    views = write_views(replay_run(result), args.report, args.rerun, force=args.force)
    return {k: str(v) for k, v in views.items()}
