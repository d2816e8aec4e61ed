"""The canonical in-memory flight log that every importer produces and every writer takes.

A :class:`FlightLog` holds named streams at their native rates, each a pandas
DataFrame whose first column is ``t`` [s from the log's first sample] followed by
the canonical columns of its role (:data:`STREAM_COLUMNS`), in SI units, world
ENU, body FLU, quaternions scalar first.  Its :class:`LogMetadata` records where
the data came from and every conversion made on the way in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

STREAM_COLUMNS: dict[str, tuple[str, ...]] = {
    "imu": ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"),
    "attitude": ("q_w", "q_x", "q_y", "q_z"),
    "altitude": ("z",),  # optional "z_dot"
    "pilot": (),  # any of q_usr_w..q_usr_z, z_usr
    "controller": (),  # logged controller outputs: Trace column names, or MOTOR_COMMANDS
    "truth": (),  # simulated true state: x, y, z, vx, vy, vz, q_*, w_*
}
"""Required columns per role (after ``t``); a stream may carry more."""

MOTOR_COMMANDS: tuple[str, ...] = tuple(f"u_{i}" for i in range(1, 13))
"""Normalised motor commands ``u_i`` in [0, 1] (0 = idle pulse, 1 = full; NaN = output off).

What a flight controller logs of its motor outputs (ArduPilot ``RCOU``, MAVLink
``SERVO_OUTPUT_RAW``): the FL-AIR command convention of the paper's gains.  They are
not the Trace's ``f_i`` [N] or ``omega_i`` [rad/s], and nothing compares them with those.
"""

OPTIONAL_COLUMNS: dict[str, tuple[str, ...]] = {
    "altitude": ("z_dot",),
    "pilot": ("q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"),
    "controller": MOTOR_COMMANDS,  # besides any Trace column
}

ROLES = tuple(STREAM_COLUMNS)


@dataclass(frozen=True, slots=True)
class LogEvent:
    """Something the log itself says happened: a flight-mode change or a text message.

    Attributes
    ----------
    t : time [s], on the log's clock (seconds from its first sample, like the streams);
        negative for what the log records before its first sample (a firmware banner,
        the mode the vehicle was in when logging started): ``t = 0`` stays the first
        sample of the streams, which replay and every figure start from.
    kind : ``"mode"`` (a flight-mode change) or ``"message"`` (a logged text line).
    text : the mode's name (``"THROW"``) or the message's text.
    code : the mode's number (ArduCopter ``18`` = THROW) or the message's severity, if known.
    """

    t: float
    kind: str
    text: str
    code: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"t": self.t, "kind": self.kind, "text": self.text, "code": self.code}


@dataclass
class LogMetadata:
    """Where a log came from and what was done to it on import.

    Attributes
    ----------
    source : path of the input.
    format : importer name (``mcap``, ``ros1bag``, ``ros2bag``, ``csv``, ``ulog``).
    topic_map : role -> source topic, message type or column group it came from.
    conversions : human lines, one per frame/unit conversion applied.
    time_source : ``log`` (record/receive time) or ``header`` (message stamps).
    start_ns : absolute time of ``t = 0`` [ns since the Unix epoch], 0 if unknown.
    warnings : human lines about what was repaired, lost or looks wrong.
    extra : importer-specific details (JSON-ready).
    """

    source: str = ""
    format: str = ""
    topic_map: dict[str, str] = field(default_factory=dict)
    conversions: list[str] = field(default_factory=list)
    time_source: str = "log"
    start_ns: int = 0
    warnings: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "source": self.source,
            "format": self.format,
            "topic_map": dict(self.topic_map),
            "conversions": list(self.conversions),
            "time_source": self.time_source,
            "start_ns": self.start_ns,
            "warnings": list(self.warnings),
            "extra": dict(self.extra),
        }


@dataclass
class FlightLog:
    """Named canonical streams plus metadata (see the module docstring).

    A stream's values may be read-only (an opened log's acc and gyro are two shared
    ``(N, 3)`` arrays, :func:`flightlog.log.columns.packed`; an estimated attitude is the
    filter's array): to edit one, assign whole columns (``imu["acc_z"] = ...``) or work
    on a ``.copy()``.
    """

    streams: dict[str, pd.DataFrame] = field(default_factory=dict)
    metadata: LogMetadata = field(default_factory=LogMetadata)
    events: list[LogEvent] = field(default_factory=list)
    """Mode changes and messages the log records, in time order (:class:`LogEvent`)."""

    def __contains__(self, role: str) -> bool:
        return role in self.streams and len(self.streams[role]) > 0

    def __repr__(self) -> str:
        """One line: source, streams with their rates, span (not the DataFrames)."""
        from flightlog.log.notebook import short_repr

        return short_repr(self)

    def summary(self) -> str:
        """Human lines: streams (samples, rate, span, columns), events, warnings."""
        from flightlog.log.notebook import summary

        return summary(self)

    def _repr_html_(self) -> str:
        """Jupyter's view: the streams and the events as tables."""
        from flightlog.log.notebook import to_html

        return to_html(self)

    def __getitem__(self, role: str) -> pd.DataFrame:
        return self.streams[role]

    @property
    def duration(self) -> float:
        """Span from the earliest to the latest sample of any stream [s]."""
        spans = [
            (float(df["t"].iloc[0]), float(df["t"].iloc[-1]))
            for df in self.streams.values()
            if len(df)
        ]
        if not spans:
            return 0.0
        return max(b for _, b in spans) - min(a for a, _ in spans)

    def warn(self, message: str) -> None:
        """Record a warning in the metadata (shown by ``flightlog info`` and reports)."""
        if message not in self.metadata.warnings:
            self.metadata.warnings.append(message)

    def rebase_time(self) -> None:
        """Shift every stream so the earliest sample is ``t = 0`` (keeps ``start_ns`` true).

        Events move with the streams; one logged before the first sample keeps its
        negative time (:class:`LogEvent`).
        """
        starts = [float(df["t"].iloc[0]) for df in self.streams.values() if len(df)]
        if not starts:
            return
        t0 = min(starts)
        if t0 != 0.0:
            for df in self.streams.values():
                df["t"] = df["t"] - t0
            self.events = [LogEvent(e.t - t0, e.kind, e.text, e.code) for e in self.events]
            self.metadata.start_ns += round(t0 * 1e9)


def mean_rate(count: int | None, first: float | None, last: float | None) -> float | None:
    """[Hz] A stream's or topic's rate, the one definition every table uses: samples
    after the first over the span, ``(count - 1) / (last - first)``; None when undefined."""
    if not count or count < 2 or first is None or last is None or not last > first:
        return None
    return (count - 1) / (last - first)


def make_stream(t: np.ndarray | list[float], **columns: np.ndarray | list[float]) -> pd.DataFrame:
    """A stream DataFrame with ``t`` first, float64 columns."""
    data = {"t": np.asarray(t, dtype=np.float64)}
    data.update({k: np.asarray(v, dtype=np.float64) for k, v in columns.items()})
    return pd.DataFrame(data)
