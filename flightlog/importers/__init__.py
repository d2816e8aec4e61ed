"""Importer registry and the :func:`open_log` facade.

Each format is one module exposing an object that satisfies :class:`Importer`.
:func:`open_log` asks every registered importer, in order, whether it
recognises the file *by its content* (magic bytes, directory layout); the first
that does reads it.  Third-party errors are translated at the boundary into
:class:`~flightlog.errors.LogFormatError`.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from flightlog.errors import LogFormatError
from flightlog.fileio import check_input
from flightlog.log.columns import VECTOR_COLUMNS, packed
from flightlog.log.types import FlightLog

if TYPE_CHECKING:
    from flightlog.log.window import TimeWindow

__all__ = ["REGISTRY", "ImportOptions", "Importer", "detect_format", "get_importer", "open_log"]


@dataclass(frozen=True)
class ImportOptions:
    """What the user may tell an importer.

    Attributes
    ----------
    topics : role -> topic (or column group) overrides, e.g. ``{"imu": "/mavros/imu/data"}``.
    time_source : ``"auto"`` (record time unless it arrives in bursts while the header
        stamps are regular), ``"log"`` (record time) or ``"header"`` (message stamps).
    mapping : path of a TOML column/unit map (CSV) or topic map (bags).
    progress : show a progress bar on a TTY.
    window : keep only this time window (``--start``/``--end``,
        :class:`flightlog.log.window.TimeWindow`).
    """

    topics: Mapping[str, str] = field(default_factory=dict)
    time_source: str = "auto"
    mapping: Path | None = None
    progress: bool = True
    window: TimeWindow | None = None


class Importer(Protocol):
    """One log format."""

    name: str

    def sniff(self, path: Path) -> bool:
        """True when ``path``'s content looks like this format (cheap: header bytes only)."""
        ...

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read the whole log into canonical streams."""
        ...


# name -> "module:attribute"; imported lazily so heavy optional dependencies load on demand.
REGISTRY: dict[str, str] = {
    "mcap": "flightlog.importers.mcap.importer:IMPORTER",
    "ros1bag": "flightlog.importers.ros.bags:ROS1_IMPORTER",
    "ros2bag": "flightlog.importers.ros.bags:ROS2_IMPORTER",
    "ulog": "flightlog.importers.ulog.importer:IMPORTER",
    "dataflash": "flightlog.importers.ardupilot.importer:IMPORTER",
    "tlog": "flightlog.importers.ardupilot.tlog:IMPORTER",
    "csv": "flightlog.importers.csv.canonical:IMPORTER",
}


def get_importer(name: str) -> Importer:
    """The registered importer ``name``."""
    module, attr = REGISTRY[name].split(":")
    imp: Importer = getattr(importlib.import_module(module), attr)
    return imp


def detect_format(path: Path) -> str:
    """Name of the importer that recognises ``path`` by content."""
    if not path.exists():
        raise LogFormatError(path, "no such file or directory")
    check_input(path, "log", directory=True)  # a FIFO or a device is never read
    if path.is_file() and path.stat().st_size == 0:
        raise LogFormatError(path, "the file is empty (0 bytes)")
    for name in REGISTRY:
        try:
            importer = get_importer(name)
        except ModuleNotFoundError:
            continue
        if importer.sniff(path):
            return name
    kind = "directory" if path.is_dir() else "file"
    raise LogFormatError(
        path,
        f"not a recognised flight log {kind} (MCAP, ROS 1 bag, ROS 2 bag, CSV, PX4 ULog, "
        "ArduPilot DataFlash or MAVLink tlog)",
    )


def with_window(
    options: ImportOptions, start: float | str | None, end: float | str | None
) -> ImportOptions:
    """``options`` with the window ``start``..``end`` (unchanged when both are None)."""
    if start is None and end is None:
        return options
    from dataclasses import replace

    from flightlog.log.window import TimeWindow

    window = TimeWindow.parse(
        None if start is None else str(start), None if end is None else str(end)
    )
    return replace(options, window=window)


def open_log(
    path: str | Path,
    options: ImportOptions | None = None,
    fmt: str | None = None,
    *,
    start: float | str | None = None,
    end: float | str | None = None,
) -> FlightLog:
    """Read any supported log into a :class:`~flightlog.log.types.FlightLog`.

    ``start``/``end``: keep only that time window, as the CLI's ``--start``/``--end``
    (seconds from the first sample, Unix seconds, or an ISO 8601 date-time); they
    replace ``options.window``.
    """
    p = Path(path)
    name = fmt or detect_format(p)
    if name not in REGISTRY:
        raise LogFormatError(p, f"unknown format {name!r} (known: {', '.join(REGISTRY)})")
    opts = with_window(options or ImportOptions(), start, end)
    log = get_importer(name).read(p, opts)
    if opts.window is not None:
        from flightlog.log.window import crop_log

        crop_log(log, opts.window)
    # acc and gyro held as the (N, 3) arrays the controller reads from the start: a
    # replay takes them as they are, and the stream a user holds stays the log's
    for role, groups in VECTOR_COLUMNS.items():
        if role in log.streams:
            log.streams[role] = packed(log.streams[role], groups)
    from flightlog.importers.sanity import check_log

    check_log(log)  # gravity self-test: frame/unit warnings into the metadata
    return log
