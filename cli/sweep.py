"""``flightlog sweep SWEEP.toml --out DIR``: Monte Carlo throws, locally or on a Dask cluster."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import loading
from flightlog.fileio import (
    MARKER,
    MARKER_TEXT,
    Output,
    check_input,
    check_outputs,
    ensure_not_input,
)

if TYPE_CHECKING:  # dask and pandas: when a sweep runs, not for the parser
    from flightlog.sweep.spec import SweepSpec


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``sweep`` parser."""
    p = sub.add_parser(
        "sweep",
        help="simulate many throws drawn from distributions; recovery envelope report",
        description=(
            "Draw throws from the distributions in SWEEP.toml (see flightlog.sweep.spec for "
            "the format), fly each with every controller configuration it compares, and "
            "write one row per throw (OUT/results.parquet) and an envelope report "
            "(OUT/report/index.html). Results depend only on the file: not on the backend, "
            "the number of workers or the chunking."
        ),
    )
    p.add_argument("sweep", type=Path, help="the sweep TOML file")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument(
        "--scheduler",
        help="address of a running Dask scheduler (tcp://HOST:PORT); default: a local cluster",
    )
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted sweep in OUT")
    p.add_argument(
        "--force", action="store_true", help="replace OUT if it holds another sweep flightlog wrote"
    )
    p.add_argument("--no-report", action="store_true", help="write the table only")
    p.add_argument(
        "--replay",
        type=int,
        metavar="THROW",
        help="fly throw THROW of the file with every contender, recording every tick, and "
        "write each one's figure report into OUT/LABEL (a throw mode's stage changes drawn "
        "as log events)",
    )
    p.set_defaults(func=run, on_interrupt=_interrupted)


def run(args: argparse.Namespace) -> int:
    """Execute ``sweep``."""
    with loading():
        from flightlog.sweep.chunk import run_chunk
        from flightlog.sweep.load import load_spec
        from flightlog.sweep.report import summary_table, write_report
        from flightlog.sweep.runner import run_sweep

    inputs = [check_input(args.sweep, "sweep file")]
    if not args.resume:
        check_outputs([Output(args.out, "--out", folder=True, force=args.force)], inputs)
    else:
        ensure_not_input(args.out, inputs)
    spec = load_spec(args.sweep)
    if args.replay is not None:
        return _replay(spec, args)
    t0 = time.perf_counter()
    table = run_sweep(
        spec,
        args.out,
        run_chunk,
        scheduler=args.scheduler,
        workers=args.workers,
        resume=args.resume,
        force=args.force,
        show_progress=sys.stderr.isatty(),
    )
    wall = time.perf_counter() - t0
    print(f"{spec.throws} throws x {len(spec.contenders)} contender(s) in {wall:.1f} s")
    print(summary_table(table).to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(f"table: {args.out / 'results.parquet'}")
    if not args.no_report:
        print(
            "report: "
            + str(
                write_report(
                    table,
                    args.out / "report",
                    title=f"sweep {args.sweep.name}",
                    sweep_file=args.sweep,
                )
            )
        )
    return 0


def _replay(spec: SweepSpec, args: argparse.Namespace) -> int:
    """``--replay THROW``: one throw, every contender, one figure report."""
    from flightlog.report.build import write_report as write_figures
    from flightlog.sweep.chunk import fly_throw
    from flightlog.sweep.throwlog import contender_runs

    flown = fly_throw(spec, args.replay)
    for label, res in flown:
        print(f"{label}: {res.outcome.summary().splitlines()[0]}")
        for t, _, name in res.stage_changes():
            print(f"    {t:7.3f} s  {name}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / MARKER).write_text(MARKER_TEXT)  # a folder of flightlog's reports
    for (label, _), run in zip(flown, contender_runs(flown), strict=True):
        slug = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label).strip("-")
        title = f"{args.sweep.name}, throw {args.replay}: {label}"
        rep = write_figures([run], args.out / slug, force=args.force, title=title)
        print(f"report ({label}): {rep.index}")
    return 0


def _interrupted(args: argparse.Namespace) -> str:
    """Ctrl-C: the finished chunks stay; ``--resume`` continues (printed by cli/main.py)."""
    from flightlog.sweep.runner import interrupted_hint

    return interrupted_hint(args)
