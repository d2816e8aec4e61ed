"""PlotJuggler-style wide CSVs: a time column, then one column per ROS message field.

PlotJuggler's CSV export (and tools that imitate it) writes ``__time`` (older
versions) or ``time`` first, in seconds (Unix time for a recording, 6 decimals),
then a column per field, named by topic and field path:
``/imu/linear_acceleration/x``, ``/imu/orientation/w``,
``/imu/orientation_covariance/[0;0]``, ``/imu/header/stamp/sec``,
``/odom/pose/pose/position/z``, ``/sonar/range``.  A row holds the fields of
the topics sampled at (about) that time; the other cells are empty.

Standard message layouts are recognised by their field names, so no TOML map
is needed: each topic becomes the same decoded rows the ROS importers produce
(:mod:`flightlog.importers.ros.decode` kinds), and
:func:`flightlog.importers.assemble.build_log` picks, converts and
times them exactly as for a bag (``--topic``, the IMU's own orientation first,
``--time-source header`` from ``header/stamp``):

=========================  ===============================================
kind (type)                fields after the topic name
=========================  ===============================================
odom (nav_msgs/Odometry)   pose/pose/orientation/{x,y,z,w}, pose/pose/
                           position/z, twist/twist/linear/{x,y,z}
pose (PoseWithCovariance-  pose/pose/orientation/..., pose/pose/position/z
Stamped)
pose (PoseStamped)         pose/orientation/..., pose/position/z
imu (sensor_msgs/Imu)      linear_acceleration/{x,y,z}, angular_velocity/
                           {x,y,z}, and orientation/{x,y,z,w} if logged
quat (QuaternionStamped)   quaternion/{x,y,z,w}
range (sensor_msgs/Range)  range, min_range, max_range
=========================  ===============================================

Times are parsed from the text exactly (decimal digits to integer
nanoseconds), so a 2026 epoch loses nothing; a first time from 1e9 s on is Unix
time (it sets the start), smaller ones are relative.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions
from flightlog.importers.assemble import Plan, build_log, make_plan
from flightlog.importers.csv import read_csv
from flightlog.importers.inventory import TopicStats
from flightlog.importers.ros.decode import KIND_COLUMNS, NO_STAMP
from flightlog.importers.streams import TopicSink
from flightlog.log.types import FlightLog

TIME_COLUMNS = ("__time", "time")
XYZW = ("x", "y", "z", "w")
I64 = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Layout:
    """A message layout: its kind and type, and the fields filling the kind's columns."""

    kind: str
    msgtype: str
    fields: tuple[str | None, ...]
    """One field path per column of :data:`flightlog.importers.ros.decode.KIND_COLUMNS`
    (None: NaN / default)."""
    required: tuple[str, ...]


def _q(base: str) -> tuple[str, ...]:
    return tuple(f"{base}/{c}" for c in ("w", "x", "y", "z"))


ACC = tuple(f"linear_acceleration/{c}" for c in "xyz")
GYRO = tuple(f"angular_velocity/{c}" for c in "xyz")
TWIST = tuple(f"twist/twist/linear/{c}" for c in "xyz")
Q_COV = _q("pose/pose/orientation")
Q_POSE = _q("pose/orientation")
LAYOUTS = (
    Layout(
        "odom",
        "nav_msgs/Odometry",
        (*Q_COV, "pose/pose/position/z", *TWIST),
        (*Q_COV, "pose/pose/position/z", TWIST[2]),
    ),
    Layout(
        "pose",
        "geometry_msgs/PoseWithCovarianceStamped",
        (*Q_COV, "pose/pose/position/z"),
        Q_COV,
    ),
    Layout("pose", "geometry_msgs/PoseStamped", (*Q_POSE, "pose/position/z"), Q_POSE),
    Layout("imu", "sensor_msgs/Imu", (*ACC, *GYRO, *_q("orientation"), None), (*ACC, *GYRO)),
    Layout("quat", "geometry_msgs/QuaternionStamped", (*_q("quaternion"), None), _q("quaternion")),
    Layout("range", "sensor_msgs/Range", ("range", "min_range", "max_range"), ("range",)),
)
"""Most specific first: an Odometry's ``pose/pose/orientation`` also ends like a pose's."""


def is_plotjuggler(header: list[str]) -> bool:
    """A time column first and ROS field paths after it."""
    return (
        len(header) >= 2
        and header[0].strip() in TIME_COLUMNS
        and any(h.strip().startswith("/") for h in header[1:])
    )


def exact_ns(text: pd.Series) -> I64:
    """Decimal seconds (text) -> integer nanoseconds, digit by digit (no float rounding)."""
    s = text.astype(str).str.strip()
    neg = s.str.startswith("-")
    parts = s.str.lstrip("+-").str.partition(".")
    whole, frac = parts[0], parts[2].str.ljust(9, "0").str[:9]
    try:
        ns = whole.replace("", "0").astype(np.int64) * 1_000_000_000 + frac.astype(np.int64)
    except (ValueError, TypeError) as err:
        raise ValueError(f"not a time in seconds: {err}") from err
    out: I64 = np.where(neg.to_numpy(), -ns.to_numpy(), ns.to_numpy()).astype(np.int64)
    return out


def _find_topics(columns: list[str]) -> list[tuple[str, Layout]]:
    """(topic, layout) for every standard message found; each column is used once."""
    free = set(columns)
    found = []
    for lay in LAYOUTS:
        first = "/" + lay.required[0]
        for col in sorted(c for c in free if c.endswith(first)):
            topic = col[: -len(first)]
            need = [f"{topic}/{f}" for f in lay.required]
            if topic and all(n in free for n in need):
                found.append((topic, lay))
                free -= {f"{topic}/{f}" for f in lay.fields if f is not None}
    return found


def _stamps(df: pd.DataFrame, topic: str, rows: npt.NDArray[np.bool_]) -> I64:
    """Header stamps [ns] of ``topic`` (ROS 2 ``sec``/``nanosec``, ROS 1 ``secs``/``nsecs``)."""
    for s, n in (("sec", "nanosec"), ("secs", "nsecs")):
        sec, nsec = f"{topic}/header/stamp/{s}", f"{topic}/header/stamp/{n}"
        if sec in df.columns and nsec in df.columns:
            a = pd.to_numeric(df.loc[rows, sec], errors="coerce").to_numpy()
            b = pd.to_numeric(df.loc[rows, nsec], errors="coerce").to_numpy()
            ok = np.isfinite(a) & np.isfinite(b)
            sec_i = np.where(ok, a, 0).astype(np.int64)  # integers: exact on any epoch
            nsec_i = np.where(ok, b, 0).astype(np.int64)
            out: I64 = np.where(ok, sec_i * 1_000_000_000 + nsec_i, NO_STAMP).astype(np.int64)
            return out
    return np.full(int(rows.sum()), NO_STAMP, np.int64)


def _sink(df: pd.DataFrame, log_ns: I64, topic: str, lay: Layout, plan: Plan) -> TopicSink:
    """The topic's rows as the ROS importers would have decoded them."""
    need = [f"{topic}/{f}" for f in lay.required]
    rows = df[need].notna().all(axis=1).to_numpy()
    cols = []
    for name, f in zip(KIND_COLUMNS[lay.kind], lay.fields, strict=True):
        col = f"{topic}/{f}" if f is not None else None
        if col is not None and col in df.columns:
            cols.append(pd.to_numeric(df.loc[rows, col], errors="coerce").to_numpy(np.float64))
        elif name == "q_ok":  # REP-145: orientation_covariance[0] = -1 means no orientation
            cov = f"{topic}/orientation_covariance/[0;0]"
            have = f"{topic}/orientation/w" in df.columns
            c0 = (
                pd.to_numeric(df.loc[rows, cov], errors="coerce").to_numpy()
                if cov in df.columns
                else np.zeros(int(rows.sum()))
            )
            cols.append(np.where((c0 == -1.0) | (not have), 0.0, 1.0))
        elif name.startswith("q_"):
            cols.append(np.zeros(int(rows.sum())))  # absent orientation: zero, i.e. none
        else:
            cols.append(np.full(int(rows.sum()), np.nan))
    sink = TopicSink(topic, lay.msgtype, lay.kind, plan.joy, int(rows.sum()))
    assert sink.acc is not None
    sink.acc.extend(log_ns[rows], _stamps(df, topic, rows), np.column_stack(cols))
    return sink


def _stats(topic: str, msgtype: str, sink: TopicSink) -> TopicStats:
    if sink.acc is None or sink.acc.n == 0:
        return TopicStats(topic, msgtype, 0)
    t = sink.acc.log_ns[: sink.acc.n]
    return TopicStats(topic, msgtype, sink.acc.n, int(t[0]), int(t[-1]))


def read_plotjuggler(path: Path, options: ImportOptions) -> FlightLog:
    """Read a PlotJuggler-style wide CSV (see the module docstring)."""
    plan = make_plan(path, options)
    try:
        df = read_csv(path, dtype={0: str}, low_memory=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise LogFormatError(path, f"not a readable CSV: {err}") from err
    df.columns = [str(c).strip() for c in df.columns]
    tcol = df.columns[0]
    df = df[df[tcol].notna()].reset_index(drop=True)
    try:
        t_ns = exact_ns(df[tcol])
    except ValueError as err:
        raise LogFormatError(path, f"column {tcol!r}: {err}") from err
    if len(t_ns) and np.any(np.diff(t_ns) < 0):
        i = int(np.flatnonzero(np.diff(t_ns) < 0)[0]) + 1
        raise LogFormatError(path, f"column {tcol!r} decreases at data row {i + 1}")
    absolute = bool(len(t_ns)) and t_ns[0] >= 1_000_000_000 * 1_000_000_000
    topics = _find_topics(list(df.columns[1:]))
    sinks = {topic: _sink(df, t_ns, topic, lay, plan) for topic, lay in topics}
    types = {topic: lay.msgtype for topic, lay in topics}
    inventory = {t: _stats(t, types[t], s) for t, s in sinks.items()}
    log = build_log(path, "csv", sinks, types, plan, inventory)
    used = {f"{t}/{f}" for t, lay in topics for f in lay.fields if f is not None}
    other = [c for c in df.columns[1:] if c not in used]
    log.metadata.extra["plotjuggler"] = {"time_column": tcol, "other_columns": len(other)}
    log.metadata.conversions.insert(
        1, f"PlotJuggler-style CSV: {len(topics)} standard topic(s) found by their field names"
    )
    if not absolute:
        log.metadata.start_ns = 0
        log.metadata.extra["time_base"] = "relative (start unknown)"
    return log
