"""Entry point of the ``flightlog`` console script.

Each sub-command lives in its own module exposing ``register(subparsers)``,
which adds its parser and sets ``func`` to a callable taking the parsed
arguments and returning the exit code.  This is the one place where failures
become messages: any :class:`FlightlogError`, and any ``OSError`` (a full disk,
a read-only folder, a permission, a symlink loop), is one line on stderr
naming the path and the reason, exit code 2; nothing a user's file or the
operating system can cause prints a traceback.  A mistyped option gets the
sub-command's usage and the nearest option's name.  Results go to stdout;
warnings, progress and the first-run compile notice to stderr.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from importlib.metadata import PackageNotFoundError, version

from cli.common import loading
from controller.errors import FlightlogError, FlightlogWarning
from flightlog.claims import release_all

COMMANDS = (
    "info", "replay", "convert", "simulate", "report", "compare", "golden", "sweep", "tune",
    "cache",
)  # fmt: skip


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


def _subparser(parser: argparse.ArgumentParser, name: str | None) -> argparse.ArgumentParser:
    """The parser of sub-command ``name`` (the top-level parser when there is none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and name in action.choices:
            sub: argparse.ArgumentParser = action.choices[name]
            return sub
    return parser


def _suggestion(parser: argparse.ArgumentParser, extras: Sequence[str]) -> str:
    """`` (did you mean --report?)`` for the first unknown option close to a known one."""
    known = [s for action in parser._actions for s in action.option_strings]
    for extra in extras:
        if extra.startswith("-"):
            close = difflib.get_close_matches(extra.split("=")[0], known, n=1, cutoff=0.6)
            if close:
                return f" (did you mean {close[0]}?)"
    return ""


def parse_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse ``argv``; an unknown argument is the sub-command's usage error, with a hint."""
    args, extras = parser.parse_known_args(argv)
    if extras:
        sub = _subparser(parser, getattr(args, "command", None))
        sub.error(f"unrecognized arguments: {' '.join(extras)}{_suggestion(sub, extras)}")
    return args


def os_error_line(err: OSError) -> str:
    """``PATH: reason`` for an operating-system error (both paths of a rename)."""
    reason = err.strerror or str(err) or type(err).__name__
    reason = reason[:1].lower() + reason[1:]
    if err.filename is None:
        return reason
    paths = str(err.filename) + (f" -> {err.filename2}" if err.filename2 else "")
    return f"{paths}: {reason}"


def _show_warning(
    message: Warning | str, category: type[Warning], *_: object, **__: object
) -> None:
    print(f"warning: {message}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code."""
    # before the sub-commands are imported: a warning while kernels are decorated is one line
    warnings.showwarning = _show_warning  # type: ignore[assignment]
    warnings.simplefilter("default", FlightlogWarning)
    parser = build_parser()
    args = parse_args(parser, argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    with loading():
        from controller.jit import set_compile_listener  # numba: once a command runs, not --help
        from flightlog.progress import CompileNotice

    # rerun's native log lines would be extra, unformatted stderr lines; its errors reach us
    os.environ.setdefault("RUST_LOG", "off")
    notice = set_compile_listener(CompileNotice())
    try:
        code: int = args.func(args)
    except FlightlogError as err:
        return _fail(args.command, str(err))
    except OSError as err:
        return _fail(args.command, os_error_line(err))
    except MemoryError:
        return _fail(args.command, "out of memory")
    except KeyboardInterrupt:
        hint = getattr(args, "on_interrupt", None)
        more = f"; {hint(args)}" if callable(hint) else ""
        print(f"flightlog {args.command}: interrupted{more}", file=sys.stderr)
        return 130
    finally:
        set_compile_listener(notice)
        release_all()  # the outputs this command claimed (flightlog.claims)
    return code


def _fail(command: str, message: str) -> int:
    """One line on stderr (a newline in a file name is shown escaped); exit code 2."""
    text = message.replace("\n", "\\n").replace("\r", "\\r")
    print(f"flightlog {command}: error: {text}", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
