"""Options shared by several sub-commands."""

from __future__ import annotations

import argparse
import gc
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from controller import ControllerParams, airframe_preset
from controller.errors import ParameterError
from controller.params import DEFAULT_VARIANT, VARIANTS
from flightlog.fileio import Output, check_input

if TYPE_CHECKING:  # imported when used: the parsers load no pandas
    from flightlog.importers import ImportOptions
    from flightlog.log.window import TimeWindow


@contextmanager
def loading() -> Iterator[None]:
    """Import a command's libraries with no collection meanwhile, then freeze what they made.

    numba, pandas and matplotlib make some 200 k objects that live as long as the
    command; the collector would traverse them in each full collection while they
    load and after (0.1-0.4 s each on a 2-core machine).  Frozen (:func:`gc.freeze`),
    they stay out of every later collection of this process.  What is frozen is all
    that lives at the end, so also the import machinery's few garbage cycles (some
    1.6 k objects, never freed): a price paid once, as this runs once or twice per
    command.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        gc.freeze()
        if enabled:
            gc.enable()


WINDOW_HELP = (
    "seconds from the log's start (its first sample), or an absolute time: ISO 8601 "
    "(2012-11-14T15:33:45Z) or Unix seconds"
)


def add_svg_option(p: argparse.ArgumentParser) -> None:
    """``--svg``: each report figure also as SVG (default: PNG only)."""
    p.add_argument(
        "--svg",
        action="store_true",
        help="also save each report figure as SVG beside its PNG (default: PNG only)",
    )


def report_formats(args: argparse.Namespace) -> tuple[str, ...]:
    """The files of each report figure: PNG, and SVG with ``--svg``."""
    return ("png", "svg") if getattr(args, "svg", False) else ("png",)


def add_import_options(p: argparse.ArgumentParser) -> None:
    """``--topic``, ``--time-source``, ``--mapping``."""
    p.add_argument(
        "--topic",
        action="append",
        default=[],
        metavar="ROLE=NAME",
        help=(
            "use topic NAME for stream ROLE (imu, attitude, altitude, pilot); repeatable; "
            "DataFlash: a message with instance and field, e.g. imu=IMU[1], altitude=BARO.Alt"
        ),
    )
    p.add_argument(
        "--time-source",
        choices=("auto", "log", "header"),
        default="auto",
        help=(
            "timestamps from the log's record (receive) time, or the message header stamps; "
            "auto (default): record time, unless it arrives in bursts and the header stamps "
            "are regular (then the stamps, with a warning saying so)"
        ),
    )
    p.add_argument("--mapping", type=Path, help="TOML column/unit map (CSV) or topic map (bags)")


def add_window_options(p: argparse.ArgumentParser) -> None:
    """``--start``, ``--end``: keep only a time window of the log (or Trace)."""
    p.add_argument("--start", metavar="TIME", help=f"keep samples from TIME on: {WINDOW_HELP}")
    p.add_argument("--end", metavar="TIME", help=f"keep samples up to TIME: {WINDOW_HELP}")


def window(args: argparse.Namespace) -> TimeWindow | None:
    """The ``--start``/``--end`` window, None when neither was given."""
    from flightlog.log.window import TimeWindow

    return TimeWindow.parse(getattr(args, "start", None), getattr(args, "end", None))


def import_options(args: argparse.Namespace, progress: bool = True) -> ImportOptions:
    """Build :class:`ImportOptions` from parsed arguments."""
    from flightlog.importers import ImportOptions

    topics: dict[str, str] = {}
    for item in args.topic:
        role, sep, name = item.partition("=")
        if not sep or not role or not name:
            raise ParameterError("--topic", f"expected ROLE=NAME, got {item!r}")
        topics[role.strip()] = name.strip()
    return ImportOptions(
        topics=topics,
        time_source=args.time_source,
        mapping=args.mapping,
        progress=progress,
        window=window(args),
    )


def add_param_options(p: argparse.ArgumentParser) -> None:
    """``--params``, ``--airframe``, ``--variant``."""
    p.add_argument(
        "--params", type=Path, help="controller parameter TOML (defaults: Table I, fl-air)"
    )
    p.add_argument("--airframe", help="airframe preset (default ardrone2)")
    p.add_argument(
        "--variant",
        choices=tuple(VARIANTS),
        help=(
            f"controller variant (default {DEFAULT_VARIANT}; "
            "see the docs of controller.params.VARIANTS)"
        ),
    )


def controller_params(args: argparse.Namespace) -> ControllerParams:
    """Build :class:`ControllerParams` from parsed arguments."""
    params = ControllerParams.from_toml(args.params) if args.params else ControllerParams()
    if args.airframe:
        params = params.replace(airframe=airframe_preset(args.airframe))
    if args.variant:
        params = params.replace(variant=args.variant)
    return params


def checked_inputs(args: argparse.Namespace, logs: Sequence[Path] = ()) -> list[Path]:
    """Check every file the command will read; return them all, for :func:`check_outputs`.

    ``logs`` are log files or ROS 2 bag directories; ``--params`` (and the
    per-side ``--params-a/-b``), ``--mapping`` and the files a CSV map names
    must be regular files.  Raises before any work when one is not.
    """
    inputs: list[Path] = []
    for log in logs:
        inputs.append(check_input(log, "log", directory=True))
    for flag in ("params", "params_a", "params_b", "mapping"):
        path: Path | None = getattr(args, flag, None)
        if path is not None:
            inputs.append(check_input(path, f"--{flag.replace('_', '-')} file"))
    mapping: Path | None = getattr(args, "mapping", None)
    if mapping is not None:
        from flightlog.importers.csv.mapping import named_files

        for log in logs:
            if log.is_file() and log.suffix.lower() == ".csv":
                inputs.extend(
                    check_input(p, "file named by the map") for p in named_files(log, mapping)
                )
    return inputs


def trace_output(path: Path | None, flag: str, force: bool) -> list[Output]:
    """A Trace output (``.csv`` with its ``.json`` sidecar, ``.parquet`` or ``.mcap``), if
    asked for."""
    if path is None:
        return []
    sidecars = (path.with_name(path.name + ".json"),) if path.suffix.lower() == ".csv" else ()
    return [
        Output(path, flag, force=force, suffixes=(".csv", ".parquet", ".mcap"), sidecars=sidecars)
    ]


def log_output(path: Path, flag: str, fmt: str, force: bool) -> Output:
    """A log output: a ROS 2 bag folder, or a file of the format's suffix."""
    from flightlog.writers import SUFFIXES

    if fmt.startswith("ros2bag"):
        return Output(path, flag, folder=True, force=force)
    return Output(path, flag, force=force, suffixes=(SUFFIXES.get(fmt, path.suffix.lower()),))
