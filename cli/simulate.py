"""``flightlog simulate SCENARIO --out LOG``: a closed-loop throw written as a flight log."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from cli.common import (
    add_param_options,
    checked_inputs,
    controller_params,
    log_output,
    trace_output,
)
from controller.errors import FlightlogWarning
from flightlog.errors import OutputError
from flightlog.fileio import check_input, check_outputs
from flightlog.to_log import result_to_log
from flightlog.trace_io import write_trace
from flightlog.writers import REGISTRY, format_for, write_log
from plant.builtin import BUILTIN, load_scenario
from sim import simulate


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``simulate`` parser."""
    p = sub.add_parser(
        "simulate",
        help="simulate a throw closed loop and write it as a flight log",
        description=(
            "Fly a throw scenario (built-in: " + ", ".join(BUILTIN) + "; or a TOML file) "
            "with the plant and the deployment controller, and write the IMU, attitude, "
            "altitude, pilot references, the controller's outputs and the plant's truth "
            "as a log (MCAP, ROS 1 bag, ROS 2 bag or CSV) that replays like a recording."
        ),
    )
    p.add_argument("scenario", help="built-in scenario name or scenario TOML file")
    p.add_argument("--out", type=Path, required=True, help="output log (.mcap, .bag, .csv, dir/)")
    p.add_argument("--format", choices=sorted(REGISTRY), help="output format (default: from --out)")
    p.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    p.add_argument("--trace", type=Path, help="also write the closed-loop Trace (.csv/.parquet)")
    p.add_argument("--from-log", type=Path, help="seed from a recorded throw: fly from its release")
    p.add_argument("--no-controller-stream", action="store_true",
                   help="leave the controller's outputs out of the log")  # fmt: skip
    p.add_argument("--truth-rate", type=float, help="decimate the truth stream to this rate [Hz]")
    p.add_argument(
        "--force",
        action="store_true",
        help="replace existing --out/--trace (a ROS 2 bag folder only if flightlog wrote it)",
    )
    p.add_argument("--json", action="store_true", help="print the outcome as JSON")
    add_param_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Execute ``simulate``."""
    fmt = args.format or format_for(args.out)
    if not fmt:
        known = ", ".join(REGISTRY)
        raise OutputError(args.out, f"cannot tell the output format (use --format: {known})")
    inputs = checked_inputs(args, [args.from_log] if args.from_log is not None else [])
    if args.scenario not in BUILTIN and Path(args.scenario).exists():
        inputs.append(check_input(Path(args.scenario), "scenario file"))
    outputs = [log_output(args.out, "--out", fmt, args.force)]
    check_outputs([*outputs, *trace_output(args.trace, "--trace", args.force)], inputs)
    params = controller_params(args)
    scenario = load_scenario(args.scenario)
    if args.from_log is not None:
        from flightlog.importers import open_log
        from flightlog.seeded import simulate_log

        result = simulate_log(open_log(args.from_log), params, scenario, seed=args.seed)
    else:
        result = simulate(scenario, params, seed=args.seed)
    log = result_to_log(
        result, controller=not args.no_controller_stream, truth_rate=args.truth_rate
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FlightlogWarning)
        written = write_log(log, args.out, fmt, force=args.force)
    notes = [str(w.message) for w in caught]
    if args.trace is not None:
        write_trace(result.trace, args.trace)
    summary = {
        "scenario": scenario.name,
        "variant": params.variant,
        "seed": args.seed,
        "out": str(written),
        "ticks": len(result.trace),
        "outcome": result.outcome.to_dict(),
        "events": result.trace.events.to_dict(),
        "writer_notes": notes,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"{scenario.name}: {len(result.trace)} ticks, variant {params.variant}, seed {args.seed}")
    print(result.outcome.summary())
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"log written to {written}")
    return 0
