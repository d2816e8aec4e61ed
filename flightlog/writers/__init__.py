"""Writers: a :class:`~flightlog.log.types.FlightLog` to MCAP, ROS 1 bag, ROS 2 bag or CSV.

:func:`write_log` picks the writer from ``fmt`` or the output name
(``.mcap``, ``.bag``, ``.csv``; a name without extension, or ending in ``/``,
is a ROS 2 bag directory, sqlite3 storage unless ``fmt="ros2bag-mcap"``; the
``-zstd`` names compress each message).
Every writer writes atomically and refuses to overwrite its input.
"""

from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from flightlog.errors import OutputError

if TYPE_CHECKING:  # the parsers list REGISTRY; pandas comes with a log
    from flightlog.log.types import FlightLog

__all__ = ["REGISTRY", "SUFFIXES", "Writer", "format_for", "write_log", "written_roles"]

CSV_ROLES = ("imu", "attitude", "altitude", "pilot", "controller")
"""The streams a canonical CSV holds (the others are listed in its warning)."""


class Writer(Protocol):
    """One output format."""

    name: str

    def write(self, log: FlightLog, path: Path) -> Path:
        """Write ``log`` to ``path`` (atomically); return the path written."""
        ...


REGISTRY: dict[str, str] = {
    "mcap": "flightlog.writers.mcap:WRITER",
    "bag": "flightlog.writers.rosbag:ROS1_WRITER",
    "ros2bag": "flightlog.writers.rosbag:ROS2_SQLITE_WRITER",
    "ros2bag-mcap": "flightlog.writers.rosbag:ROS2_MCAP_WRITER",
    "ros2bag-zstd": "flightlog.writers.rosbag:ROS2_SQLITE_ZSTD_WRITER",
    "ros2bag-mcap-zstd": "flightlog.writers.rosbag:ROS2_MCAP_ZSTD_WRITER",
    "csv": "flightlog.writers.csv:WRITER",
}


SUFFIXES: dict[str, str] = {"mcap": ".mcap", "bag": ".bag", "csv": ".csv"}
"""The file suffix of each file format (the ROS 2 bag formats are folders)."""


def format_for(path: Path) -> str:
    """Writer name implied by an output path."""
    suffix = path.suffix.lower()
    by_suffix = {s: name for name, s in SUFFIXES.items()}
    return by_suffix.get(suffix, "ros2bag" if not suffix else "")


def written_roles(log: FlightLog, fmt: str) -> list[str]:
    """The streams of ``log`` a writer of format ``fmt`` writes (ROS targets: all of them)."""
    roles = [r for r in log.streams if r in log]
    return [r for r in roles if r in CSV_ROLES] if fmt == "csv" else roles


def write_log(
    log: FlightLog, path: str | Path, fmt: str | None = None, force: bool = False
) -> Path:
    """Write ``log`` in format ``fmt`` (default: from the path).

    ``force``: a ROS 2 bag folder that flightlog wrote is replaced (files are always).
    """
    p = Path(path)
    name = fmt or format_for(p)
    if name not in REGISTRY:
        raise OutputError(p, f"cannot tell the output format (use one of {', '.join(REGISTRY)})")
    module, attr = REGISTRY[name].split(":")
    writer: Writer = getattr(importlib.import_module(module), attr)
    if force and dataclasses.is_dataclass(writer) and hasattr(writer, "force"):
        writer = dataclasses.replace(writer, force=True)
    return writer.write(log, p)
