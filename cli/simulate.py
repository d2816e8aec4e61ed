"""``flightlog simulate SCENARIO [--out LOG] [--report DIR]``: a closed-loop throw.

Prints the outcome and, for the paper's two throws, the comparison with the
paper (:mod:`flightlog.report.paper_check`); writes the throw as a flight log
(``--out``), its figure report (``--report``) and its Trace (``--trace``) when
asked.  The log records the controller that flew it (:mod:`flightlog.log.provenance`).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import (
    add_param_options,
    add_svg_option,
    checked_inputs,
    controller_params,
    loading,
    log_output,
    report_formats,
    trace_output,
)
from controller.errors import FlightlogWarning
from flightlog.errors import OutputError
from flightlog.fileio import Output, check_input, check_outputs
from flightlog.writers import REGISTRY, format_for, write_log
from plant.builtin import BUILTIN, load_scenario

if TYPE_CHECKING:  # the closed loop, pandas and the report: when a throw is flown
    from sim import SimResult

SCENARIO_HELP = """\
scenario TOML: any subset of the fields; what a file omits keeps the default (the
defaults are paper-test-1, whose full file is sample_logs/paper-test-1.toml). Top level:
name, description, duration [s]; tables [hand] (t_grab, t_lift, hold_attitude, t_push,
push_duration, push_acc [m/s^2], push_direction, push_profile, spin [rad/s], spin_time,
release_height [m], jolt_*), [pilot] (z_usr [m], q_usr, t_land, [[pilot.joystick]]
keyframes t, roll, pitch, yaw [rad]), [sensors] (acc_noise, gyro_noise, gyro_bias,
attitude_noise, altimeter_noise, ...), [ground] (crash_speed, crash_tilt), [sim] (physics_rate,
controller_rate [Hz]). For example:

    name = "high-spin"
    duration = 12.0
    [hand]
    spin = [0.0, 0.0, 12.0]
    release_height = 2.5

Unknown keys and wrong types are errors naming the key; an empty file is an error
(name a built-in to fly the defaults)."""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``simulate`` parser."""
    p = sub.add_parser(
        "simulate",
        help="simulate a throw closed loop and write it as a flight log",
        description=(
            "Fly a throw scenario (built-in: " + ", ".join(BUILTIN) + "; or a TOML file) "
            "with the plant and the deployment controller, and write the IMU, attitude, "
            "altitude, pilot references, the controller's outputs and the plant's truth "
            "as a log (MCAP, ROS 1 bag, ROS 2 bag or CSV) that replays like a recording "
            "and records the controller that flew it. Prints the outcome, and for "
            "paper-test-1 and paper-test-2 a table of the paper's numbers against this run."
        ),
        epilog=SCENARIO_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", help="built-in scenario name or scenario TOML file")
    p.add_argument("--out", type=Path, help="output log (.mcap, .bag, .csv, dir/); default: none")
    p.add_argument("--report", type=Path, metavar="DIR", help="write the figure report into DIR")
    p.add_argument("--format", choices=sorted(REGISTRY), help="output format (default: from --out)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument(
        "--trace",
        type=Path,
        help="also write the closed-loop Trace (.csv/.parquet, or .mcap beside the log's streams)",
    )
    p.add_argument("--from-log", type=Path, help="seed from a recorded throw: fly from its release")
    p.add_argument("--no-controller-stream", action="store_true",
                   help="leave the controller's outputs out of the log")  # fmt: skip
    p.add_argument("--truth-rate", type=float, help="decimate the truth stream to this rate [Hz]")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace existing --out/--trace/--report (a folder only if flightlog wrote it)",
    )
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")
    add_param_options(p)
    add_svg_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``simulate``."""
    with loading():
        from flightlog.report import Run, Trajectory, paper_check
        from flightlog.report.views import write_views
        from flightlog.run import sensitivity
        from flightlog.run.to_log import result_to_log
        from flightlog.run.trace_io import write_trace
        from sim import simulate

    fmt = _check_paths(args)
    params = controller_params(args)
    scenario = load_scenario(args.scenario)
    source = _scenario_provenance(args.scenario)
    if args.from_log is not None:
        from flightlog.importers import open_log
        from flightlog.run.seeded import simulate_log

        result = simulate_log(open_log(args.from_log), params, scenario, seed=args.seed)
    else:
        result = simulate(scenario, params, seed=args.seed)
    result.trace.metadata.update(source)
    written = _write_log(args, result, fmt) if args.out is not None else None
    notes = written[1] if written else []
    if args.trace is not None:  # as .mcap beside the simulated log's streams
        sim_log = result_to_log(result) if args.trace.suffix.lower() == ".mcap" else None
        write_trace(result.trace, args.trace, log=sim_log)
    run = Run(scenario.name, result.trace, Trajectory.from_truth(result.plant_frame()))
    rows = paper_check.check(run.trace, run.trajectory)
    trials = sensitivity.of_trace(result.trace) if rows else None
    report: Path | None = None
    if args.report:
        views = write_views(run, args.report, force=args.force, formats=report_formats(args))
        report = views["report"]
    summary = {
        "scenario": scenario.name,
        "variant": params.variant,
        "params_digest": params.digest(),
        "seed": args.seed,
        "out": str(written[0]) if written else None,
        "ticks": len(result.trace),
        "outcome": result.outcome.to_dict(),
        "events": result.trace.events.to_dict(),
        "paper_check": [paper_check.row_dict(r) for r in rows or []],
        "sensitivity": [dataclasses.asdict(t) for t in trials or []],
        "report": str(report) if report else None,
        "writer_notes": notes,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{scenario.name}: {len(result.trace)} ticks, variant {params.variant}, seed {args.seed}")
    print(result.outcome.summary())
    if rows:
        missed = sum(r.ok is False for r in rows)
        verdict = "all within" if not missed else f"{missed} of {len(rows)} outside"
        print(f"\nthe paper against this run ({verdict} tolerance):")
        print(paper_check.text_table(rows))
    if trials:
        print("\nthe same throw with other hardware (* in force; time from free fall to handover):")
        print("\n".join(sensitivity.summary_lines(trials)))
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    if written:
        print(f"log written to {written[0]}")
    if report:
        print(f"report written to {report}")
    return 0


def _check_paths(args: argparse.Namespace) -> str:
    """Check inputs and outputs before any work; the log format ("" without ``--out``)."""
    fmt = ""
    if args.out is not None:
        fmt = args.format or format_for(args.out)
        if not fmt:
            known = ", ".join(REGISTRY)
            raise OutputError(args.out, f"cannot tell the output format (use --format: {known})")
    inputs = checked_inputs(args, [args.from_log] if args.from_log is not None else [])
    if args.scenario not in BUILTIN and Path(args.scenario).exists():
        inputs.append(check_input(Path(args.scenario), "scenario file"))
    outputs = [log_output(args.out, "--out", fmt, args.force)] if args.out is not None else []
    if args.report is not None:
        outputs.append(Output(args.report, "--report", folder=True, force=args.force))
    check_outputs([*outputs, *trace_output(args.trace, "--trace", args.force)], inputs)
    return fmt


def _write_log(args: argparse.Namespace, result: SimResult, fmt: str) -> tuple[Path, list[str]]:
    """The throw as a flight log in ``--out``; (path written, the writer's notes)."""
    from flightlog.run.to_log import result_to_log

    log = result_to_log(
        result, controller=not args.no_controller_stream, truth_rate=args.truth_rate
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FlightlogWarning)
        written = write_log(log, args.out, fmt, force=args.force)
    return written, [str(w.message) for w in caught]


def _scenario_provenance(name: str) -> dict[str, str]:
    """A scenario file's path and SHA-256 for the Trace's metadata ({} for a built-in)."""
    if name in BUILTIN:
        return {}
    from flightlog.run.replay import file_digest

    path = Path(name)
    return {"scenario_file": str(path), "scenario_sha256": file_digest(path)}
