"""Putting a log's streams on the controller clock, causally, with gaps reported.

Every value used at a tick ``t_k`` was measured at or before ``t_k`` (pandas
``merge_asof`` backward): a replay never sees the future.  A value older than
the stream's staleness limit at a tick is a *gap*: altitude there becomes NaN
("not measured", which the thrust law handles), attitude and pilot references
hold their last value, and every gap is listed in :class:`Alignment` and in the
log's warnings, never filled silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller import ControllerInputs
from flightlog.errors import MissingStreamError
from flightlog.log.columns import ACC, GYRO, stacked
from flightlog.log.types import FlightLog

FloatArray = npt.NDArray[np.float64]

MIN_STALENESS = 0.25
"""Floor of the staleness limit [s]; the limit is max(this, 3 x the stream's median period)."""


@dataclass(frozen=True)
class Gap:
    """An interval in which a stream had no fresh sample."""

    role: str
    start: float
    end: float

    @property
    def duration(self) -> float:
        """Length [s]."""
        return self.end - self.start

    def __str__(self) -> str:
        return f"{self.role}: {self.duration:.3f} s without data at t = {self.start:.3f} s"


@dataclass
class Alignment:
    """Streams sampled on one clock: ``frame`` has ``t`` plus every aligned column."""

    frame: pd.DataFrame
    gaps: list[Gap] = field(default_factory=list)
    staleness: dict[str, float] = field(default_factory=dict)


def median_period(t: FloatArray) -> float:
    """Median sample spacing [s] (inf for fewer than two samples)."""
    if len(t) < 2:
        return float("inf")
    return float(np.median(np.diff(t)))


def stream_gaps(role: str, t: FloatArray, limit: float | None = None) -> list[Gap]:
    """Intervals where consecutive samples are further apart than ``limit``.

    The default limit is ``max(0.1 s, 5 x median period)``: the irregular
    AR.Drone bag's 60 ms hiccups are not gaps, its 1 s hole at 34.1 s is.
    """
    if len(t) < 2:
        return []
    if limit is None:
        limit = max(0.1, 5.0 * median_period(t))
    dt = np.diff(t)
    idx = np.flatnonzero(dt > limit)
    return [Gap(role, float(t[i]), float(t[i + 1])) for i in idx]


def summarise_gaps(gaps: list[Gap], shown: int = 3) -> list[str]:
    """One warning line per stream: how many gaps, their total, the largest ones."""
    lines = []
    for role in dict.fromkeys(g.role for g in gaps):
        mine = sorted((g for g in gaps if g.role == role), key=lambda g: -g.duration)
        total = sum(g.duration for g in mine)
        largest = ", ".join(f"{g.duration:.3f} s at t = {g.start:.3f} s" for g in mine[:shown])
        more = f" (largest: {largest})" if len(mine) > 1 else f": {largest}"
        lines.append(f"gap: {role}: {len(mine)} gap(s), {total:.3f} s without data in all{more}")
    return lines


def staleness_limit(t: FloatArray) -> float:
    """Default staleness for a stream sampled at ``t``."""
    return max(MIN_STALENESS, 3.0 * median_period(t))


def align(
    log: FlightLog,
    clock: npt.ArrayLike,
    roles: tuple[str, ...] | None = None,
    staleness: dict[str, float] | None = None,
) -> Alignment:
    """Sample the streams ``roles`` (default: all) of ``log`` onto ``clock`` [s], causally.

    Columns keep their names (a column name present in two roles is taken from
    the first); ``<role>_age`` gives each tick's sample age [s].  Ticks before a
    stream's first sample are NaN for that stream.
    """
    # the clock as it is (often the IMU's own time column), read-only, not copied twice
    clock_t = np.asarray(clock, dtype=np.float64).view()
    clock_t.flags.writeable = False
    ticks = pd.DataFrame({"t": clock_t}, copy=False)
    columns: dict[str, Any] = {"t": ticks["t"]}
    gaps: list[Gap] = []
    limits: dict[str, float] = {}
    for role in roles or tuple(log.streams):
        if role not in log:
            continue
        df = log[role]
        if not _increasing(df["t"].to_numpy()):
            df = df.sort_values("t")
        t_src = df["t"].to_numpy(dtype=np.float64)
        limit = (staleness or {}).get(role, staleness_limit(t_src))
        limits[role] = limit
        cols = [c for c in df.columns if c not in columns]
        if np.array_equal(t_src, ticks["t"].to_numpy()):  # ticks on the stream's own samples
            for c in cols:  # the merge's identity: the stream's columns (shared, copy-on-write)
                columns[c] = df[c].reset_index(drop=True)
            # each tick minus itself: zero, one read-only value for all ticks (160 MB of
            # zeros for the IMU and its estimated attitude at 10 M rows)
            age = pd.Series(np.broadcast_to(np.float64(0.0), (len(ticks),)), copy=False)
        else:
            src = df.rename(columns={"t": "_t_src"}).copy()
            src["t"] = src["_t_src"]
            merged = pd.merge_asof(ticks, src[["t", "_t_src", *cols]], on="t",
                                   direction="backward")  # fmt: skip
            age = merged["t"] - merged["_t_src"]
            for c in cols:
                columns[c] = merged[c].to_numpy()
        columns[f"{role}_age"] = age.to_numpy()
        stale = (age > limit).to_numpy()
        if stale.any():
            edges = np.diff(np.concatenate([[0], stale.astype(np.int8), [0]]))
            for a, b in zip(
                np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True
            ):
                gaps.append(Gap(role, float(ticks["t"].iloc[a]), float(ticks["t"].iloc[b])))
    return Alignment(frame=pd.DataFrame(columns, copy=False), gaps=gaps, staleness=limits)


def _increasing(t: npt.NDArray[Any]) -> bool:
    """Strictly increasing (so sorting would keep every row where it is)."""
    return bool(len(t) < 2 or (t[1:] > t[:-1]).all())


def _attitude_from_start(log: FlightLog) -> FlightLog:
    """``log`` with its attitude stream extended back over the IMU samples before it starts."""
    from flightlog.log.attitude import estimate_attitude_before

    imu, att = log["imu"], log["attitude"].sort_values("t")
    pre = estimate_attitude_before(imu, att.iloc[0])
    if pre.empty:
        return log
    log.warn(
        f"attitude: the first {float(att['t'].iloc[0] - pre['t'].iloc[0]):.3f} s "
        f"({len(pre)} IMU ticks before the first logged attitude sample) come from the "
        "complementary filter, run backward from that sample"
    )
    cols = ["t", "q_w", "q_x", "q_y", "q_z"]
    filled = pd.concat([pre[cols], att[cols]], ignore_index=True)
    return FlightLog(streams={**log.streams, "attitude": filled}, metadata=log.metadata)


def controller_inputs(
    log: FlightLog,
    rate: float | None = None,
    z_usr: float = 0.5,
) -> tuple[ControllerInputs, Alignment]:
    """The controller's input series from ``log``.

    The controller ticks on the IMU samples, or at ``rate`` [Hz] from the first
    IMU sample when given (then the IMU is aligned causally too).  Attitude comes
    from the ``attitude`` stream, or from the complementary filter
    (:func:`flightlog.log.attitude.estimate_attitude`) when the log has none; IMU ticks
    before the logged attitude starts get the filter run backward from its first
    sample (:func:`flightlog.log.attitude.estimate_attitude_before`), not dropped.
    """
    if "imu" not in log:
        why = log.metadata.extra.get("missing_streams", {}).get("imu")  # the importer's reason
        raise MissingStreamError(log.metadata.source, "imu", why or "the log has no IMU stream")
    imu = log["imu"]
    t_imu = imu["t"].to_numpy(dtype=np.float64)
    if "attitude" not in log:
        from flightlog.log.attitude import estimate_attitude

        log.streams["attitude"] = estimate_attitude(imu)
        log.warn("no attitude stream: attitude estimated from the IMU (complementary filter)")
        log.metadata.topic_map.setdefault("attitude", "estimated from imu")
    if rate is None:
        clock = t_imu
    else:
        if rate <= 0:
            raise MissingStreamError(log.metadata.source, "rate", f"rate must be > 0, got {rate}")
        clock = np.arange(t_imu[0], t_imu[-1] + 0.5 / rate, 1.0 / rate)
    roles = tuple(r for r in ("imu", "attitude", "altitude", "pilot") if r in log)
    al = align(_attitude_from_start(log), clock, roles=roles)
    fr = al.frame
    # drop leading ticks before the first attitude sample (nothing to act on yet)
    have_q = fr["q_w"].notna().to_numpy()
    if not have_q.any():
        raise MissingStreamError(log.metadata.source, "attitude", "no attitude sample at any tick")
    first = int(np.argmax(have_q))
    if first > 0:
        log.warn(f"{first} IMU ticks before the first attitude sample were skipped")
    fr = fr.iloc[first:].reset_index(drop=True)
    have_imu = fr["acc_x"].notna().to_numpy()
    if not have_imu.all():  # (no copy of every column when nothing is dropped)
        fr = fr[have_imu].reset_index(drop=True)
    # one definition of a gap everywhere (info, replay, report): the stream's own
    # timestamps, stream_gaps' limit; the ticks' staleness only decides what goes NaN
    for line in summarise_gaps(
        [g for r in roles for g in stream_gaps(r, log[r]["t"].to_numpy(dtype=np.float64))]
    ):
        log.warn(line)
    if "altitude" in log:
        z = fr["z"].to_numpy(dtype=np.float64).copy()
        stale = (fr["altitude_age"] > al.staleness["altitude"]).to_numpy()
        z[stale] = np.nan
        z_dot = fr["z_dot"].to_numpy(dtype=np.float64).copy() if "z_dot" in fr else None
        if z_dot is not None:
            z_dot[stale] = np.nan
    else:
        z = None
        z_dot = None
    q_usr = None
    zu: FloatArray | float = z_usr
    if "pilot" in log:
        if "q_usr_w" in fr:
            qu = fr[["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z"]].to_numpy(dtype=np.float64)
            qu[np.isnan(qu).any(axis=1)] = (1.0, 0.0, 0.0, 0.0)
            q_usr = qu
        if "z_usr" in fr:
            zz = fr["z_usr"].to_numpy(dtype=np.float64)
            zu = np.where(np.isnan(zz), z_usr, zz)
    inputs = ControllerInputs.from_arrays(
        fr["t"].to_numpy(),
        stacked(fr, ACC),
        stacked(fr, GYRO),
        stacked(fr, ["q_w", "q_x", "q_y", "q_z"]),
        z=z,
        z_dot=z_dot,
        q_usr=q_usr,
        z_usr=zu,
    )
    return inputs, al
