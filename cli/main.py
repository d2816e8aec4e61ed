"""Entry point of the ``flightlog`` console script.

Each sub-command lives in its own module exposing ``register(subparsers)``,
which adds its parser and sets ``func`` to a callable taking the parsed
arguments and returning the exit code.  Any :class:`FlightlogError` becomes one
line on stderr and exit code 2; nothing a user's file can cause prints a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version

from controller.errors import FlightlogError, FlightlogWarning

COMMANDS = ("info", "replay", "convert", "simulate", "report", "compare", "golden", "sweep")


def _version() -> str:
    try:
        return version("flightlog")
    except PackageNotFoundError:
        return "0+unknown"


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser."""
    parser = argparse.ArgumentParser(
        prog="flightlog",
        description=(
            "Replay, simulate and report hand-launched quadrotor recoveries with the "
            "Abaunza-Castillo deployment controller."
        ),
    )
    parser.add_argument("--version", action="version", version=f"flightlog {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"cli.{name}")
        except ModuleNotFoundError as err:
            if err.name == f"cli.{name}":
                continue  # command not built yet
            raise
        module.register(sub)
    return parser


def _show_warning(
    message: Warning | str, category: type[Warning], *_: object, **__: object
) -> None:
    print(f"warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    warnings.showwarning = _show_warning  # type: ignore[assignment]
    warnings.simplefilter("default", FlightlogWarning)
    try:
        code: int = args.func(args)
    except FlightlogError as err:
        print(f"flightlog {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"flightlog {args.command}: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
