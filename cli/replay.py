"""``flightlog replay LOG``: the controller driven by a recording, open or closed loop.

LOG may also be a directory (every log in it, recursively) or a quoted glob:
then every log is replayed on the sweep backends (a local Dask cluster, or
``--scheduler``) and one summary table is written (``--summary``) and printed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import (
    add_import_options,
    add_param_options,
    add_svg_option,
    add_window_options,
    checked_inputs,
    controller_params,
    import_options,
    loading,
    report_formats,
    trace_output,
)
from flightlog.errors import OutputError
from flightlog.fileio import Output, atomic_path, check_outputs

if TYPE_CHECKING:  # the parser loads no pandas, report or rerun: each run imports its own
    from controller import ControllerParams
    from flightlog.report.context import Run

EPILOG = """\
batch mode: LOG is a directory (searched recursively) or a quoted glob such as
'logs/**/*.mcap'; a ROS 2 bag directory counts as one log and a glob never looks
inside it.  --mapping, --topic, --time-source, --params and --variant apply to
every log.  The table (and --summary FILE) has one row per log; the last line
says how many logs were replayed, skipped (not a log) and unreadable.

exit status: 0 done; 1 batch mode with at least one unreadable log (unless
--allow-partial); 2 error (nothing written).
"""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``replay`` parser."""
    p = sub.add_parser(
        "replay",
        help="replay a log, or a directory of logs, through the controller (open or closed loop)",
        description=(
            "Feed a recorded log (MCAP, ROS 1 bag, ROS 2 bag, CSV, PX4 ULog, ArduPilot DataFlash, "
            "MAVLink tlog) to the "
            "deployment controller and print the detected events: launch (gamma_mu), "
            "free-fall intervals (gamma_a) and recovery (gamma_R). With --closed-loop the "
            "hand phase comes from the log and the simulated plant flies from the release. "
            "Given a directory or a quoted glob, every log in it is replayed (on the local "
            "cores, or --scheduler) into one summary table."
        ),
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "log",
        type=Path,
        help="a log file or ROS 2 bag directory; or a directory of logs, or a quoted glob",
    )
    p.add_argument(
        "--closed-loop",
        action="store_true",
        help="fly the simulated plant from the log's release (the hand phase is the log)",
    )
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed for --closed-loop")
    p.add_argument(
        "--summary", type=Path, help="batch mode: write the summary table (.csv/.parquet)"
    )
    p.add_argument("--scheduler", help="batch mode: a Dask scheduler address (tcp://HOST:PORT)")
    p.add_argument("--workers", type=int, help="batch mode: local worker processes")
    p.add_argument(
        "--out",
        type=Path,
        help="write the Trace here (.csv, .parquet, or .mcap: the controller's signals beside "
        "the log's own topics, for Foxglove/Lichtblick and PlotJuggler)",
    )
    p.add_argument("--rate", type=float, help="controller rate [Hz] (default: tick on IMU samples)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--report",
        type=Path,
        metavar="DIR",
        help="write the figure and interactive reports into DIR (batch mode: one per log, "
        "and DIR/index.html listing them all)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help=(
            "replace existing outputs: files named by --out/--rerun/--summary, and a --report "
            "folder that flightlog wrote (never a folder holding other files)"
        ),
    )
    p.add_argument("--rerun", type=Path, metavar="FILE.rrd", help="write a rerun recording")
    add_svg_option(p)
    p.add_argument(
        "--allow-partial",
        action="store_true",
        help="batch mode: exit 0 even when some logs were unreadable (default: exit 1)",
    )
    add_import_options(p)
    add_window_options(p)
    add_param_options(p)
    p.set_defaults(func=run)


def is_batch(target: Path) -> bool:
    """A glob, or a directory of logs (not itself a ROS 2 bag, which has a metadata.yaml).

    A file is one log, whatever its name (decided before the batch runner's pandas loads).
    """
    if target.is_file():
        return False
    from flightlog.batch.runner import find_logs, is_glob

    if is_glob(target):
        return True
    if not target.is_dir() or (target / "metadata.yaml").is_file():
        return False
    return bool(find_logs(target))


def run(args: argparse.Namespace) -> int:
    """Execute ``replay``."""
    if is_batch(args.log):
        return _run_batch(args)
    if args.summary is not None:
        raise OutputError(
            args.summary,
            f"--summary is the table of a batch (a directory or glob of logs); {args.log} is "
            "one log: use --json for its summary, --out for its Trace",
        )
    for flag in ("allow_partial", "scheduler", "workers"):
        if getattr(args, flag):
            raise OutputError(str(args.log), f"--{flag.replace('_', '-')} is for batch mode only")
    inputs = checked_inputs(args, [args.log])
    outputs = [
        *trace_output(args.out, "--out", args.force),
        *([Output(args.report, "--report", folder=True, force=args.force)] if args.report else []),
        *(
            [Output(args.rerun, "--rerun", force=args.force, suffixes=(".rrd",))]
            if args.rerun
            else []
        ),
    ]
    check_outputs(outputs, inputs)  # before the replay, not after
    if args.report is None:
        return _run_one(args)
    from flightlog.report.interactive.job import cancel_early, start_early

    start_early(args.log)  # the page's writer imports bokeh on the other core meanwhile
    try:
        return _run_one(args)
    finally:
        cancel_early()  # where no report took it (an error on the way)


def _run_one(args: argparse.Namespace) -> int:
    """One log, its outputs checked: replay it, write what was asked, print the summary."""
    with loading():
        from flightlog.log.verdict import log_verdict
        from flightlog.report.sources import replay_run
        from flightlog.run.outcome import OPEN_LOOP_OUTCOME
        from flightlog.run.replay import replay
        from flightlog.run.trace_io import write_trace

        if args.report is not None or args.rerun is not None:
            import flightlog.report.views  # noqa: F401  (matplotlib)
    params = controller_params(args)
    options = import_options(args, sys.stderr.isatty())
    if args.closed_loop:
        return _run_closed_loop(args, params, options)
    result = replay(args.log, params, options, rate=args.rate)
    if args.out is not None:
        write_trace(result.trace, args.out, log=result.log)
    summary = result.summary()
    summary.update(_write_views(args, replay_run(result)))
    _warn(args, summary["warnings"])
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    verdict = log_verdict(result.trace)
    if verdict is not None:
        print(verdict.headline())
    print(
        f"{summary['source']} ({summary['format']}): {summary['samples']} ticks, "
        f"{summary['duration_s']:.2f} s, variant {summary['variant']}, scaling {summary['scaling']}"
    )
    print(result.trace.events.summary(thrown=verdict is None or verdict.is_throw))
    print(f"outcome: {OPEN_LOOP_OUTCOME}")
    if args.out is not None:
        print(f"trace written to {args.out}")
    if args.report is not None:
        print(f"report written to {summary['report']}")
    if args.rerun is not None:
        print(f"rerun recording written to {summary['rerun']}")
    return 0


def _warn(args: argparse.Namespace, warnings: list[str]) -> None:
    """The log's warnings, on stderr (stdout carries results only, e.g. ``--json``)."""
    for w in warnings:
        print(f"warning: {args.log}: {w}", file=sys.stderr)


def _write_views(args: argparse.Namespace, run: Run) -> dict[str, str]:
    """The ``--report`` directory and ``--rerun`` file, when asked for; their paths."""
    from flightlog.report.views import write_views

    if args.report is None and args.rerun is None:
        return {}
    views = write_views(run, args.report, args.rerun, args.force, report_formats(args))
    return {k: str(v) for k, v in views.items()}


def _run_closed_loop(args: argparse.Namespace, params: ControllerParams, options: object) -> int:
    """``--closed-loop``: the log's hand phase, then the plant flies from its release."""
    from flightlog.importers import open_log
    from flightlog.report.context import Run, Trajectory
    from flightlog.run.outcome import run_outcome
    from flightlog.run.replay import file_digest
    from flightlog.run.seeded import simulate_log
    from flightlog.run.trace_io import write_trace

    log = open_log(args.log, options)  # type: ignore[arg-type]
    sim = simulate_log(log, params, seed=args.seed)
    trace = sim.trace
    trace.metadata["source_sha256"] = file_digest(args.log)
    if args.out is not None:
        write_trace(trace, args.out, log=log)
    t_release = float(trace.metadata.get("t_release_from_log", float("nan")))
    plant = sim.plant_frame()
    trajectory = Trajectory.from_truth(plant[plant["t"] >= t_release])  # the hand: the log's
    warnings = list(log.metadata.warnings) + list(trace.metadata.get("assumptions", []))
    summary = {
        "source": str(args.log),
        "mode": "closed-loop",
        "release_from_log_s": t_release,
        "events": trace.events.to_dict(),
        "outcome": {**run_outcome(trace), **sim.outcome.to_dict()},
        "warnings": warnings,
    }
    summary.update(_write_views(args, Run(f"{args.log.stem} (closed loop)", trace, trajectory)))
    _warn(args, warnings)
    if args.json:
        print(json.dumps(summary, indent=2, default=str))
        return 0
    print(f"{args.log} closed loop from the logged release at {t_release:.3f} s, "
          f"variant {params.variant}")  # fmt: skip
    print(trace.events.summary())
    print(sim.outcome.summary())
    for key in ("report", "rerun"):
        if key in summary:
            print(f"{key} written to {summary[key]}")
    return 0


def _run_batch(args: argparse.Namespace) -> int:
    """Every log of a directory or glob; one summary table (exit 1 when any is unreadable)."""
    import pandas as pd

    from flightlog.batch.runner import replay_many, scan_logs

    for flag in ("out", "rerun"):
        if getattr(args, flag) is not None:
            raise OutputError(
                str(args.log), f"--{flag} names one output; in batch mode use --summary"
            )
    if args.closed_loop:
        raise OutputError(str(args.log), "--closed-loop replays one log at a time")
    scan = scan_logs(args.log)
    if not scan.logs:
        raise OutputError(str(args.log), "no readable logs found")
    inputs = checked_inputs(args, scan.logs)
    params = controller_params(args)
    outputs = []
    if args.summary is not None:
        outputs.append(
            Output(args.summary, "--summary", force=args.force, suffixes=(".csv", ".parquet"))
        )
    if args.report is not None:
        outputs.append(Output(args.report, "--report", folder=True, force=args.force))
    check_outputs(outputs, inputs)
    scheduler = args.scheduler or ("inline" if args.workers == 1 else None)
    options = import_options(args, progress=False)
    if args.report is not None:
        from flightlog.batch.runner import replay_with_index

        table = replay_with_index(args.log, scan.logs, args.report, args.force, params, scheduler,
                                  args.workers, sys.stderr.isatty(), options)  # fmt: skip
    else:
        table = replay_many(
            scan.logs, params, scheduler, args.workers, sys.stderr.isatty(), options
        )
    if args.summary is not None:
        with atomic_path(args.summary) as tmp:
            if args.summary.suffix.lower() == ".parquet":
                table.to_parquet(tmp, index=False)
            else:
                table.to_csv(tmp, index=False)
    failed = int(table["error"].notna().sum()) if "error" in table else 0
    counts = (
        f"{len(table) - failed} logs replayed, {len(scan.skipped)} skipped (not a log), "
        f"{failed} unreadable"
    )
    if args.json:
        print(table.to_json(orient="records", indent=2))
    else:
        shown = ["log", "verdict", "t_launch", "free_falls", "first_free_fall_s", "t_recovered",
                 "recovery_after_launch_s", "category", "anomalies", "warnings",
                 "error"]  # fmt: skip
        # a column no log fills (no category of a real log, no error) is left out
        cols = [c for c in shown if c in table and table[c].notna().any()]
        with pd.option_context("display.width", 200, "display.max_colwidth", 60):
            print(table[cols].to_string(index=False, float_format="%.3f", na_rep="-"))
        print(counts)
        if args.summary is not None:
            print(f"summary written to {args.summary}")
        if args.report is not None:
            print(f"reports and index written to {args.report / 'index.html'}")
    if failed and not args.allow_partial:
        print(
            f"flightlog replay: {failed} of {len(table)} logs unreadable "
            "(exit 1; --allow-partial accepts a partial batch)",
            file=sys.stderr,
        )
        return 1
    return 0
