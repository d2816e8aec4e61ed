"""``flightlog convert IN OUT``: any supported log to MCAP, ROS 1 bag, ROS 2 bag or CSV."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import (
    add_import_options,
    add_window_options,
    checked_inputs,
    import_options,
    loading,
    log_output,
)
from flightlog.errors import OutputError
from flightlog.fileio import check_outputs
from flightlog.writers import REGISTRY, format_for, write_log, written_roles

if TYPE_CHECKING:  # pandas: when a log is read, not for the parser
    from flightlog.log.types import FlightLog

EPILOG = """\
IN may also be a saved Trace (.parquet): it is then written as OUT (.mcap for
Foxglove/PlotJuggler, .csv or .parquet), the Trace alone.
OUT's format comes from --format or its name: .mcap, .bag, .csv; a name without
an extension is a ROS 2 bag directory (sqlite3; --format ros2bag-mcap for mcap
storage).  The canonical streams become flightlog's topics (/imu, /attitude,
...); every other topic of an MCAP or bag input is carried as it was (into MCAP
byte for byte; into a bag re-encoded between ROS 1 and ROS 2 where needed).
Whatever the output cannot hold is named in one warning.  --start/--end keep a
time window.  Exit status: 0 converted; 1 converted, but the input was damaged
and messages were lost (the warning on stderr says how many and when); 2 error,
nothing written.
"""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``convert`` parser."""
    p = sub.add_parser(
        "convert",
        help="convert a log to MCAP, ROS 1 bag, ROS 2 bag or canonical CSV",
        description=(
            "Read a log (MCAP, ROS 1 bag, ROS 2 bag, CSV, PX4 ULog, ArduPilot DataFlash, "
            "MAVLink tlog) into canonical streams "
            "and write them as MCAP (ROS 2 messages), a ROS 1 bag, a ROS 2 bag or the "
            "canonical CSV. A damaged input yields what is intact."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("input", type=Path, help="the log file or ROS 2 bag directory to read")
    p.add_argument("output", type=Path, help="the file or ROS 2 bag directory to write")
    p.add_argument("--format", choices=tuple(REGISTRY), help="output format (default: from OUT)")
    p.add_argument("--force", action="store_true", help="replace OUT if it exists")
    add_import_options(p)
    add_window_options(p)
    p.set_defaults(func=run)


def check_output(inputs: list[Path], out: Path, fmt: str, force: bool) -> None:
    """Refuse an output that is, holds or lies inside an input, or exists without ``force``."""
    if not fmt:
        raise OutputError(out, f"cannot tell the output format (use --format {'|'.join(REGISTRY)})")
    check_outputs([log_output(out, "OUT", fmt, force)], inputs)


def summary(log: FlightLog, out: Path, fmt: str) -> list[str]:
    """What was written: one line, then one per stream, then the carried topics."""
    from flightlog.writers._carry import other_topics

    lines = [f"wrote {out} ({fmt}) from {log.metadata.source} ({log.metadata.format})"]
    for role in written_roles(log, fmt):
        df = log.streams[role]
        span = f"{float(df['t'].iloc[0]):.3f}-{float(df['t'].iloc[-1]):.3f} s" if len(df) else "-"
        source = log.metadata.topic_map.get(role, "")
        lines.append(f"  {role:<10} {len(df):>9} samples  {span:<20} {source}")
    others = other_topics(log)
    if others and fmt != "csv" and log.metadata.format in ("mcap", "ros1bag", "ros2bag"):
        lines.append(
            f"  + the source's {len(others)} other topic(s), as they were "
            "(any that could not be carried are named in the warning)"
        )
    return lines


def run(args: argparse.Namespace) -> int:
    """Execute ``convert``."""
    with loading():
        from flightlog.importers import open_log

    if args.input.suffix.lower() == ".parquet" and args.input.is_file():
        return _convert_trace(args)
    fmt = args.format or format_for(args.output)
    check_output(checked_inputs(args, [args.input]), args.output, fmt, args.force)
    log = open_log(args.input, import_options(args, sys.stderr.isatty()))
    for w in log.metadata.warnings:
        print(f"flightlog convert: warning: {args.input}: {w}", file=sys.stderr)
    write_log(log, args.output, fmt, force=True)  # replacing was allowed by check_output
    print("\n".join(summary(log, args.output, fmt)))
    lost = log.metadata.extra.get("lost")
    return 1 if lost and lost.get("messages_lost") != 0 else 0


def _convert_trace(args: argparse.Namespace) -> int:
    """A saved Trace (``.parquet``) to ``.mcap`` (for Foxglove/PlotJuggler), ``.csv`` or
    ``.parquet``: the Trace alone, without a log (``replay LOG --out x.mcap`` adds one)."""
    from cli.common import trace_output
    from flightlog.run.trace_io import read_trace, write_trace

    check_outputs(trace_output(args.output, "OUT", args.force), checked_inputs(args, [args.input]))
    write_trace(read_trace(args.input), args.output)
    print(f"wrote {args.output} (Trace) from {args.input} (Trace)")
    return 0
