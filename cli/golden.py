"""``flightlog golden check|update [DIR]``: regression against stored golden Traces."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cli.common import (
    add_import_options,
    add_param_options,
    checked_inputs,
    controller_params,
    import_options,
    loading,
)
from controller import ControllerParams
from controller.errors import ParameterError

if TYPE_CHECKING:  # pandas: when the goldens are read, not for the parser
    from flightlog.importers import ImportOptions


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``golden`` parser."""
    p = sub.add_parser(
        "golden",
        help="compare replays of the sample logs with their golden Traces",
        description=(
            "check: replay every log that has a NAME.golden.parquet beside it and compare "
            "per signal (exit 1 when any departs). update --force: rewrite the goldens from "
            "the current controller, showing what changed (without --force: what would "
            "change, nothing written). Each golden records the settings it was made with "
            "(variant, parameters, --mapping/--topic/--time-source) and both actions replay "
            "with those; --params/--variant/--airframe or the import options given here "
            "replace them (update records the new ones)."
        ),
    )
    p.add_argument("action", choices=("check", "update"))
    p.add_argument("directory", nargs="?", type=Path, default=Path("sample_logs"))
    p.add_argument(
        "--tolerance",
        action="append",
        default=[],
        metavar="SIGNAL=ATOL",
        help="absolute tolerance for a signal or glob (e.g. 'omega_*=0.01'); repeatable",
    )
    p.add_argument("--all", action="store_true", help="list every signal, not only the worst")
    p.add_argument(
        "--force", action="store_true", help="update: rewrite the goldens (without it: a dry run)"
    )
    add_import_options(p)
    p.set_defaults(time_source=None)
    add_param_options(p)
    p.set_defaults(func=run)


def _overrides(items: list[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name] = float(value)
        except ValueError:
            raise ParameterError("--tolerance", f"expected SIGNAL=NUMBER, got {item!r}") from None
        if not sep:
            raise ParameterError("--tolerance", f"expected SIGNAL=NUMBER, got {item!r}")
    return out


def _explicit(args: argparse.Namespace) -> tuple[ControllerParams | None, ImportOptions | None]:
    """Settings the user gave on the command line (None: use each golden's own)."""
    params = controller_params(args) if args.params or args.airframe or args.variant else None
    given = args.mapping is not None or args.topic or args.time_source is not None
    if args.time_source is None:
        args.time_source = "log"
    options = import_options(args, progress=False) if given else None
    return params, options


def run(args: argparse.Namespace) -> int:
    """Execute ``golden``."""
    with loading():
        from flightlog.run import golden

    if not args.directory.is_dir():
        raise ParameterError("directory", f"{args.directory} is not a directory")
    checked_inputs(args)
    params, options = _explicit(args)
    overrides = _overrides(args.tolerance)
    if args.action == "update":
        changes = golden.update(args.directory, params, overrides, options, write=args.force)
        if not changes:
            print(f"no goldens under {args.directory}")
            return 1
        print(golden.format_table(changes, only_departing=not args.all))
        changed = sum(not c.passed for c in changes)
        if not args.force:
            print(
                f"{len(changes)} golden(s) would be rewritten ({changed} changed beyond "
                "tolerance); nothing written: use --force to rewrite them",
                file=sys.stderr,
            )
            return 1
        print(f"{len(changes)} golden(s) rewritten; {changed} changed beyond tolerance")
        return 0
    results = golden.check(args.directory, params, overrides, options)
    if not results:
        print(f"no golden logs under {args.directory}")
        return 1
    failing = [r for r in results if not r.passed]
    print(golden.format_table(results, verbose=args.all))
    print(f"{len(results) - len(failing)} of {len(results)} replays match their goldens")
    return 1 if failing else 0
