"""``flightlog report TRACE --out DIR``: the figure report of a saved Trace."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from cli.common import add_svg_option, add_window_options, loading, report_formats, window
from flightlog.fileio import Output, check_input, check_outputs


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``report`` parser."""
    p = sub.add_parser(
        "report",
        help="write the paper-style figure report of a Trace file",
        description=(
            "Draw the figures of the paper (Figs. 5-23: accelerometer norm and thresholds, "
            "switching terms with the events a/b/c, references, attitude against q_d, Euler "
            "angles, altitude, torques and motors) for a Trace written by 'flightlog replay "
            "--out', as PNG (and SVG with --svg) plus a self-contained index.html with the "
            "metrics, parameters and conversions. The directory is written atomically."
        ),
    )
    p.add_argument("trace", type=Path, help="a Trace file (.csv, .parquet or .mcap)")
    p.add_argument(
        "--out",
        type=Path,
        help="report directory (default: <trace name>-report in the current directory)",
    )
    p.add_argument(
        "--force", action="store_true", help="replace an existing --out folder that flightlog wrote"
    )
    p.add_argument("--title", help="page title (default: from the input file's name)")
    p.add_argument("--label", help="name of the run in the legends (default: file and variant)")
    add_svg_option(p)
    add_window_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``report``."""
    with loading():
        from flightlog.report import write_report  # matplotlib: not for the parser
        from flightlog.report.sources import trace_file_run

    out: Path = args.out if args.out is not None else Path(f"{args.trace.stem}-report")
    inputs = [check_input(args.trace, "Trace file")]
    check_outputs([Output(out, "--out", folder=True, force=args.force)], inputs)
    run = trace_file_run(args.trace, args.label)
    win = window(args)
    if win is not None:
        from flightlog.log.window import crop_trace

        run = dataclasses.replace(run, trace=crop_trace(run.trace, win, args.trace))
    result = write_report(
        [run], out, force=args.force, title=args.title, formats=report_formats(args)
    )
    drawn = sum(1 for f in result.figures if f.skipped is None)
    print(f"report written to {result.index} ({drawn} figures)")
    for f in result.figures:
        if f.skipped:
            print(f"  not drawn: {f.name}: {f.skipped}")
    return 0
