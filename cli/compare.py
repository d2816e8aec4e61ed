"""``flightlog compare A B --report DIR``: two runs overlaid in the same figures.

A and B are each a Trace file or a log.  A log is replayed, with the shared
``--params/--airframe/--variant`` overridden per side by ``--params-a``,
``--variant-a`` (and ``-b``).  To compare two controller settings on one log,
give the log once: ``flightlog compare LOG --variant-b paper --report DIR``
replays it twice (B defaults to A).  With ``--closed-loop`` each side is flown
instead: the log's hand phase, then the simulated plant from the logged release
under that side's controller (:func:`flightlog.run.seeded.simulate_log`), so two
controllers are compared on what the throw came to (recovered, crashed, impact,
altitude lost), not only on their open-loop signals.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import (
    add_import_options,
    add_param_options,
    add_svg_option,
    checked_inputs,
    controller_params,
    import_options,
    loading,
    report_formats,
)
from controller import VARIANTS, ControllerParams
from flightlog.errors import ParameterError
from flightlog.fileio import Output, check_outputs

if TYPE_CHECKING:  # the parser loads no pandas or report: each function imports its own
    from flightlog.importers import ImportOptions
    from flightlog.report import Run


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``compare`` parser."""
    p = sub.add_parser(
        "compare",
        help="overlay two runs (Traces or replayed logs) in one report",
        description=(
            "Overlay two controller runs in the report's figures, with their metrics and "
            "parameters side by side. A and B are Trace files or logs; logs are replayed. "
            "Per-side settings (--params-a, --variant-b, ...) apply to logs only. Give one log "
            "and a per-side setting to compare two controller settings on the same recording, "
            "e.g. 'flightlog compare throw.mcap --variant-b paper --report cmp/'. With "
            "--closed-loop both sides fly the throw from its logged release in the simulated "
            "plant and the outcomes are compared."
        ),
    )
    p.add_argument("a", type=Path, help="run A: a Trace file or a log")
    p.add_argument("b", type=Path, nargs="?", help="run B (default: A again, with B's settings)")
    p.add_argument("--report", type=Path, required=True, metavar="DIR", help="report directory")
    p.add_argument(
        "--force", action="store_true", help="replace an existing DIR that flightlog wrote"
    )
    p.add_argument("--labels", nargs=2, metavar=("LABEL_A", "LABEL_B"), help="names in legends")
    p.add_argument("--rate", type=float, help="controller rate [Hz] for replayed logs")
    p.add_argument("--title", help="page title")
    p.add_argument(
        "--closed-loop",
        action="store_true",
        help="fly each side from the log's release in the simulated plant; compare outcomes",
    )
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed for --closed-loop")
    for side in "ab":
        p.add_argument(f"--params-{side}", type=Path, help=f"parameter TOML for {side.upper()}")
        p.add_argument(
            f"--variant-{side}", choices=VARIANTS, help=f"controller variant for {side.upper()}"
        )
    add_import_options(p)
    add_param_options(p)
    add_svg_option(p)
    p.set_defaults(func=run)


def _side_params(args: argparse.Namespace, side: str, path: Path) -> ControllerParams | None:
    """The side's parameters: shared options, then the per-side overrides (logs only)."""
    from flightlog.report.sources import is_trace_file

    own_params: Path | None = getattr(args, f"params_{side}")
    own_variant: str | None = getattr(args, f"variant_{side}")
    if is_trace_file(path):
        if own_params is not None or own_variant is not None:
            raise ParameterError(
                f"--params-{side}/--variant-{side}",
                f"{side.upper()} ({path}) is a Trace file; settings apply to replayed logs only",
            )
        return None
    params = controller_params(args)
    if own_params is not None:
        params = ControllerParams.from_toml(own_params)
        if args.airframe:
            params = params.replace(airframe=controller_params(args).airframe)
    if own_variant is not None:
        params = params.replace(variant=own_variant)
    return params


def _label(args: argparse.Namespace, side: str, path: Path, other: Path, run: Run) -> str:
    """A legend name that tells the sides apart: the setting that differs, else the file."""
    own_params: Path | None = getattr(args, f"params_{side}")
    own_variant: str | None = getattr(args, f"variant_{side}")
    if path.resolve() == other.resolve() or own_params or own_variant:
        if own_params is not None:
            return own_params.stem
        return str(run.trace.metadata.get("variant") or path.stem)
    return path.stem


def run(args: argparse.Namespace) -> int:
    """Execute ``compare``."""
    with loading():
        from flightlog.report import Run, unique_labels, write_report
        from flightlog.report.metrics import run_metrics
        from flightlog.report.sources import load_run
        from flightlog.run.outcome import OPEN_LOOP_OUTCOME, command_differences

    a: Path = args.a
    b: Path = args.b if args.b is not None else args.a
    inputs = checked_inputs(args, [a, b])
    check_outputs([Output(args.report, "--report", folder=True, force=args.force)], inputs)
    options = import_options(args, sys.stderr.isatty())
    sides = (("a", a, b), ("b", b, a))
    if args.closed_loop:
        return _closed_loop(args, sides, options)
    loaded = [load_run(p, _side_params(args, s, p), options, rate=args.rate) for s, p, _ in sides]
    if args.labels:
        labels = unique_labels(list(args.labels))
    else:
        labels = unique_labels(
            [_label(args, *side, r) for side, r in zip(sides, loaded, strict=True)]
        )
    runs = [
        Run(lab, r.trace, r.trajectory, r.log_events) for lab, r in zip(labels, loaded, strict=True)
    ]
    result = write_report(
        runs, args.report, force=args.force, title=args.title, formats=report_formats(args)
    )
    metrics = [run_metrics(r.trace) for r in runs]
    keys = ("outcome", "crashed", "impact_speed", "anomalies", "t_launch", "free_fall_duration",
            "t_recovered", "recovery_after_launch", "max_error", "rotor_saturation")  # fmt: skip
    rows = [(ma, mb) for ma, mb in zip(*metrics, strict=True) if ma.key in keys]
    for line in _verdict_lines(runs):
        print(line)
    width = max(len(ma.label) for ma, _ in rows)
    col = max(14, *(len(m.text()) for pair in rows for m in pair), *map(len, labels))
    print(f"{'':{width}}  {labels[0]:>{col}}  {labels[1]:>{col}}")
    for ma, mb in rows:
        print(f"{ma.label:{width}}  {ma.text():>{col}}  {mb.text():>{col}}  {ma.unit}")
    for line in command_differences(runs[0].trace, runs[1].trace):
        print(line)
    print(f"outcome: {OPEN_LOOP_OUTCOME}")
    print(f"comparison written to {result.index}")
    return 0


def _verdict_lines(runs: list[Run]) -> list[str]:
    """Each log's verdict (once when both sides replay the same log)."""
    from flightlog.log.verdict import log_verdict

    seen: dict[str, str] = {}
    for r in runs:
        v = log_verdict(r.trace)
        if v is not None:
            seen.setdefault(str(r.trace.metadata.get("source_sha256") or r.label), v.headline())
    return list(dict.fromkeys(seen.values()))


OUTCOME_ROWS = (
    ("recovered", "recovered", ""),
    ("time_to_recovery", "recovery after release", "s"),
    ("crashed", "crashed", ""),
    ("impact_speed", "impact speed (first contact)", "m/s"),
    ("t_contact", "first ground contact", "s"),
    ("altitude_lost", "altitude lost", "m"),
    ("min_height", "min height", "m"),
    ("free_fall_duration", "free fall", "s"),
    ("settled_attitude_error", "settled attitude error", "rad"),
    ("max_rate", "max body rate", "rad/s"),
)


def _cell(v: object) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def _closed_loop(
    args: argparse.Namespace, sides: tuple[tuple[str, Path, Path], ...], options: ImportOptions
) -> int:
    """``--closed-loop``: both sides flown from the log's release; outcomes side by side."""
    from flightlog.importers import open_log
    from flightlog.report import Run, Trajectory, unique_labels, write_report
    from flightlog.report.sources import is_trace_file
    from flightlog.run.replay import file_digest
    from flightlog.run.seeded import simulate_log

    runs, outcomes = [], []
    for side, path, other in sides:
        if is_trace_file(path):
            raise ParameterError("--closed-loop", f"{path} is a Trace file; it needs a log")
        params = _side_params(args, side, path)
        sim = simulate_log(open_log(path, options), params, seed=args.seed)
        sim.trace.metadata["source_sha256"] = file_digest(path)
        run = Run("", sim.trace, Trajectory.from_truth(sim.plant_frame()))
        runs.append((_label(args, side, path, other, run), run))
        outcomes.append(sim.outcome.to_dict())
    labels = list(args.labels) if args.labels else [lab for lab, _ in runs]
    labels = unique_labels([f"{lab} (closed loop)" for lab in labels])
    named = [Run(lab, r.trace, r.trajectory) for lab, (_, r) in zip(labels, runs, strict=True)]
    result = write_report(
        named, args.report, force=args.force, title=args.title, formats=report_formats(args)
    )
    width = max(len(label) for _, label, _ in OUTCOME_ROWS)
    col = max(14, *(len(lab) for lab in labels))
    print(f"{'':{width}}  {labels[0]:>{col}}  {labels[1]:>{col}}")
    for key, label, unit in OUTCOME_ROWS:
        a, b = (_cell(o.get(key)) for o in outcomes)
        print(f"{label:{width}}  {a:>{col}}  {b:>{col}}  {unit}")
    print(f"comparison written to {result.index}")
    return 0
