"""Options shared by several sub-commands."""

from __future__ import annotations

import argparse
from pathlib import Path

from controller import ControllerParams, airframe_preset
from controller.errors import ParameterError
from controller.params import DEFAULT_VARIANT, VARIANTS
from flightlog.importers import ImportOptions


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
        choices=("log", "header"),
        default="log",
        help="timestamps from the log's record time (default) or the message header stamps",
    )
    p.add_argument("--mapping", type=Path, help="TOML column/unit map (CSV) or topic map (bags)")


def import_options(args: argparse.Namespace, progress: bool = True) -> ImportOptions:
    """Build :class:`ImportOptions` from parsed arguments."""
    topics: dict[str, str] = {}
    for item in args.topic:
        role, sep, name = item.partition("=")
        if not sep or not role or not name:
            raise ParameterError("--topic", f"expected ROLE=NAME, got {item!r}")
        topics[role.strip()] = name.strip()
    return ImportOptions(
        topics=topics, time_source=args.time_source, mapping=args.mapping, progress=progress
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
