"""``flightlog tune TUNE.toml --out DIR``: gains tuned on the Monte Carlo envelope, validated."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.common import loading
from flightlog.fileio import Output, check_input, check_outputs, ensure_not_input


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``tune`` parser."""
    p = sub.add_parser(
        "tune",
        help="search gains and thresholds that recover more throws; prove them on new throws",
        description=(
            "TUNE.toml is a sweep file (flightlog/sweep/spec.py) with a [tune] table "
            "(flightlog/tune/spec.py) naming the parameters to search and their ranges, the "
            "constraints, the trial budget and the seed. Every trial flies the sweep's throws "
            "(the same throws each time); Optuna's TPE sampler picks the next trial. The best "
            "set and the starting one (Table I) are then flown on throws drawn with another "
            "seed, and the report says whether the gain survives there (Wilson intervals, a "
            "Newcombe paired interval for the margin). Writes DIR/tuned.toml (replay, "
            "simulate, compare and sweep take it with --params / params = ...), "
            "DIR/validation.toml (flightlog sweep DIR/validation.toml --replay N flies one "
            "validation throw with both) and DIR/report/index.html."
        ),
    )
    p.add_argument("tune", type=Path, help="the tune file (a sweep file with a [tune] table)")
    p.add_argument(
        "--out", type=Path, required=True, help="output directory (the study lives here)"
    )
    p.add_argument(
        "--scheduler",
        help="address of a running Dask scheduler (tcp://HOST:PORT); default: a local cluster",
    )
    p.add_argument("--workers", type=int, help="local worker processes (default: one per core)")
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue the study in DIR (a larger trials extends it)",
    )
    p.add_argument("--force", action="store_true",
                   help="replace DIR if it holds another study flightlog wrote")  # fmt: skip
    p.add_argument("--no-report", action="store_true", help="write tuned.toml and the tables only")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``tune``."""
    with loading():
        from flightlog.tune.run import run_tune

    inputs = [check_input(args.tune, "tune file")]
    if args.resume:
        ensure_not_input(args.out, inputs)
    else:
        check_outputs([Output(args.out, "--out", folder=True, force=args.force)], inputs)
    result = run_tune(args.tune, args.out, scheduler=args.scheduler, workers=args.workers,
                      resume=args.resume, force=args.force, show_progress=True)  # fmt: skip
    res, pair = result.study, result.paired
    kt, _, lt, ht = pair.share("tuned")
    kb, _, lb, hb = pair.share("base")
    lo, hi = pair.interval
    print(f"{len(res.trials)} trials on {res.baseline.n} tuning throws, validated on {pair.n} "
          f"new throws, in {result.seconds:.1f} s")  # fmt: skip
    best = "none met the constraints" if res.best_number is None else f"trial {res.best_number}"
    print(f"best: {best}; tuning throws: tuned {100 * res.best.share:.1f} % vs "
          f"{result.label} {100 * res.baseline.share:.1f} %")  # fmt: skip
    print(f"validation: tuned {100 * kt / pair.n:.1f} % [{100 * lt:.1f}-{100 * ht:.1f}] vs "
          f"{result.label} {100 * kb / pair.n:.1f} % [{100 * lb:.1f}-{100 * hb:.1f}] recovered "
          f"and flew on; margin {100 * pair.margin:+.1f} points [{100 * lo:+.1f} to "
          f"{100 * hi:+.1f}] (95 %, Newcombe paired)")  # fmt: skip
    from flightlog.tune.report import verdict

    print(verdict(result))
    print(f"parameters: {args.out / 'tuned.toml'}")
    if not args.no_report:
        from flightlog.tune.report import write_report

        print(f"report: {write_report(result, args.out / 'report')}")
    sys.stdout.flush()
    return 0
