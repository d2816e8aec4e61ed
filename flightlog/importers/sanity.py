"""Gravity self-test: do a log's frames and units look right?

Run by :func:`flightlog.importers.open_log` after every import.  On *still*
segments of the IMU (0.5 s windows in which every accelerometer component
varies by less than 3 % of ``|a|`` and ``|gyro|`` stays under 0.15) the
accelerometer reads gravity alone, so in canonical units and frames:

* ``|a|`` is about 9.81 m/s^2 (about 1 suggests g units, about 1000 milli-g);
* the specific force points *up*: ``(0, 0, +9.81)`` on body z when level,
  and, turned into the world with the log's attitude, ``+9.81`` on world z
  (about ``-9.81`` suggests NED/FRD data read as ENU/FLU); without an attitude
  stream the body test is used when every still segment is level;
* the attitude's up axis matches the accelerometer's direction (a
  disagreement of more than 25 deg suggests a wrong quaternion order, Euler
  sequence or frame).

The gyro's unit is judged by :mod:`flightlog.importers.gyro_unit` from independent evidence
(the same sensor's attitude, the accelerometer's turn between still segments,
saturation plateaus, the range), and warned about only when no piece of it
contradicts deg/s; another sensor's attitude (wheel odometry, motion capture;
``metadata.extra["attitude_source"]["same_sensor_as_imu"]`` False) is never
compared with the gyro.  Each finding is a warning naming the fix and saying
how sure it is; the figures go to ``metadata.extra["gravity_self_test"]``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller.params import G
from controller.rows import row_norms
from flightlog.importers.frames import quat_multiply, rotate_vectors
from flightlog.importers.gyro_unit import judge, saturation, still_pairs
from flightlog.log.columns import ACC, GYRO, column, row_norm
from flightlog.log.types import FlightLog

FloatArray = npt.NDArray[np.float64]

WINDOW = 0.5
"""Length of a still window [s]."""
ACC_STEADY = 0.03
"""Largest per-component accelerometer standard deviation in a still window, relative to |a|."""
GYRO_STILL = 0.15
"""Largest |gyro| in a still window (in the gyro's own units, rad/s when right)."""
DISAGREE_DEG = 25.0
"""Attitude-vs-accelerometer tilt disagreement on still segments that is reported [deg]."""
MAX_SAMPLES = 200_000
"""Still samples and attitude intervals used at most (evenly thinned beyond; keeps imports fast)."""


@dataclass
class GravityCheck:
    """What the self-test measured (NaN / None where it could not)."""

    still_seconds: float = 0.0
    acc_norm: float = math.nan
    body_mean: tuple[float, float, float] | None = None
    world_z: float | None = None
    tilt_disagreement_deg: float | None = None
    gyro_max: float = math.nan
    gyro_to_attitude_rate: float | None = None
    gyro_unit: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return asdict(self)


@dataclass(frozen=True)
class Windows:
    """The IMU cut into windows: each sample's window, which windows have a steady
    accelerometer, and each window's largest |gyro|."""

    bins: npt.NDArray[np.int64]
    steady: pd.Series
    gyro_max: pd.Series

    def mask(self, gyro_still: float = GYRO_STILL) -> npt.NDArray[np.bool_]:
        """Per sample: in a steady window whose |gyro| stays under ``gyro_still``."""
        ok = self.steady & (self.gyro_max < gyro_still)
        return ok.reindex(self.bins).fillna(False).to_numpy(dtype=bool)


def windows(imu: pd.DataFrame, window: float = WINDOW) -> Windows:
    """Cut ``imu`` into ``window``-second windows (see the module docstring)."""
    t = column(imu, "t")
    acc = [column(imu, c) for c in ACC]
    gyro = row_norm(imu, GYRO)
    bins = np.floor((t - t[0]) / window).astype(np.int64) if len(t) else np.zeros(0, np.int64)
    if len(bins) and not any(np.isnan(a).any() for a in acc) and (np.diff(bins) >= 0).all():
        return _sorted_windows(bins, acc, gyro)
    frame = pd.DataFrame({"x": acc[0], "y": acc[1], "z": acc[2]})
    frame["g"] = gyro
    frame["bin"] = bins
    grouped = frame.groupby("bin")
    stats = grouped[["x", "y", "z"]].agg(["mean", "std"])
    count = grouped.size()
    norm = np.sqrt(sum(stats[(c, "mean")] ** 2 for c in "xyz"))
    spread = pd.concat([stats[(c, "std")] for c in "xyz"], axis=1).max(axis=1)
    steady = (count >= 5) & (spread < ACC_STEADY * norm)
    return Windows(bins, steady, grouped["g"].max())


def _sorted_windows(
    bins: npt.NDArray[np.int64], acc: Sequence[FloatArray], gyro: FloatArray
) -> Windows:
    """:func:`windows` for time-ordered samples without NaN accelerations (``acc``: the
    x, y, z columns): each window a contiguous segment, reduced by numpy instead of a
    pandas group-by, a column at a time.

    Why: 20 ms of a 200k-sample IMU's import went to the group-by (``bench_import.py``);
    this takes about 4.  Mean and standard deviation are the same to rounding (pandas
    sums with compensation), so only a window at its threshold to the last bit could
    be judged differently.  A column at a time, the deviations of a 10 M-sample log
    are one 80 MB temporary, not three (N, 3) ones.
    """
    starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    count = np.diff(np.r_[starts, len(bins)])
    mean = np.empty((len(starts), 3))
    std = np.empty((len(starts), 3))
    with np.errstate(invalid="ignore", divide="ignore"):  # an inf sample: a NaN window
        for j, a in enumerate(acc):
            mean[:, j] = np.add.reduceat(a, starts) / count
            dev = np.repeat(mean[:, j], count)
            np.subtract(a, dev, out=dev)
            std[:, j] = np.sqrt(
                np.add.reduceat(np.multiply(dev, dev, out=dev), starts) / (count - 1)
            )
            del dev
    std[count < 2] = np.nan
    norm = np.sqrt(mean[:, 0] ** 2 + mean[:, 1] ** 2 + mean[:, 2] ** 2)
    spread = np.fmax(np.fmax(std[:, 0], std[:, 1]), std[:, 2])  # NaN only if all are
    index = pd.Index(bins[starts], name="bin")
    steady = pd.Series((count >= 5) & (spread < ACC_STEADY * norm), index=index)
    return Windows(bins, steady, pd.Series(np.fmax.reduceat(gyro, starts), index=index))


def still_mask(
    imu: pd.DataFrame, window: float = WINDOW, gyro_still: float = GYRO_STILL
) -> npt.NDArray[np.bool_]:
    """Per IMU sample: does it lie in a still window (see the module docstring)?"""
    if len(imu) == 0:
        return np.zeros(0, dtype=bool)
    return windows(imu, window).mask(gyro_still)


def _held_attitude(log: FlightLog, t: FloatArray) -> tuple[FloatArray, npt.NDArray[np.bool_]]:
    att = log["attitude"]
    ta = att["t"].to_numpy(dtype=np.float64)
    idx = np.searchsorted(ta, t, side="right") - 1
    ok = idx >= 0
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy(dtype=np.float64)[np.clip(idx, 0, None)]
    return q, ok & np.isfinite(q).all(axis=1)


def _check_norm(res: GravityCheck, norms: FloatArray) -> None:
    """|a| at rest against g, 1 (g units), 1000 (milli-g); sure when many still segments of
    several attitudes agree."""
    n = float(np.median(norms))
    spread = float(np.std(norms) / n) if n > 0 else math.inf
    sure = "high" if res.still_seconds >= 2.0 and spread < 0.05 else "medium"
    how = f"confidence {sure}: {res.still_seconds:g} s still, spread {spread:.1%}"
    if abs(n - 1.0) < 0.15:
        res.warnings.append(
            f"|a| ≈ {n:.2f} on still segments: the accelerometer looks like it is in g ({how}); "
            'set acc unit = "g" in the map (m/s^2 expected)'
        )
    elif abs(n - 1000.0) < 150.0:
        res.warnings.append(
            f"|a| ≈ {n:.0f} on still segments: the accelerometer looks like it is in milli-g "
            f'({how}); set acc unit = "mg" in the map (m/s^2 expected)'
        )
    elif abs(n - G) > 1.0 and sure == "high":
        res.warnings.append(
            f"|a| ≈ {n:.3g} on still segments, expected about {G} ({how}): "
            "check the accelerometer unit"
        )


def _check_vertical(log: FlightLog, res: GravityCheck, t: FloatArray, acc: FloatArray) -> None:
    fix = 'this looks like NED/FRD; use frame = "NED" in the map'
    n = row_norms(acc)
    if "attitude" in log:
        q, ok = _held_attitude(log, t)
        if ok.any():
            world = rotate_vectors(q[ok], acc[ok])
            res.world_z = float(np.mean(world[:, 2]))
            cos = np.clip(world[:, 2] / n[ok], -1.0, 1.0)
            angle = float(np.degrees(np.median(np.arccos(cos))))
            res.tilt_disagreement_deg = angle
            if np.median(cos) < -0.9:
                res.warnings.append(
                    f"specific force points down in the world on still segments "
                    f"(world z ≈ {res.world_z:.1f} m/s^2 with the log's attitude): {fix}"
                )
            elif angle > DISAGREE_DEG:
                res.warnings.append(
                    f"attitude and accelerometer disagree by {angle:.0f} deg on still segments: "
                    "check the quaternion order (xyzw/wxyz), the Euler sequence and the frames"
                )
            return
    level = np.abs(acc[:, 2]) > 0.9 * n
    if level.all() and np.all(acc[:, 2] < 0):
        res.warnings.append(
            f"acc_z ≈ {np.median(acc[:, 2]):.1f} on still segments: {fix} (confidence low: "
            "a vehicle lying upside down the whole time reads the same)"
        )


def _attitude_rate_ratio(log: FlightLog) -> float | None:
    """Median |mean gyro| / attitude rotation rate over intervals turning faster than 0.5 rad/s."""
    imu, att = log["imu"], log["attitude"]
    t = imu["t"].to_numpy(dtype=np.float64)
    w = imu[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(dtype=np.float64)
    ta = att["t"].to_numpy(dtype=np.float64)
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy(dtype=np.float64)
    if len(t) < 10 or len(ta) < 10:
        return None
    # integral of the gyro (trapezoid) at the attitude times -> mean body rate per interval
    cum = np.vstack([np.zeros(3), np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t)[:, None], axis=0)])
    at = np.column_stack([np.interp(ta, t, cum[:, k]) for k in range(3)])
    i = np.arange(0, len(ta) - 1, max(1, (len(ta) - 1) // MAX_SAMPLES))  # interval i: i -> i+1
    dt = ta[i + 1] - ta[i]
    inside = (ta[i] >= t[0]) & (ta[i + 1] <= t[-1]) & (dt > 0) & (dt < 0.1)
    rel = quat_multiply(q[i] * np.array([1.0, -1.0, -1.0, -1.0]), q[i + 1])
    angle = 2.0 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), np.abs(rel[:, 0]))
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = angle / dt
        gyro_rate = np.linalg.norm(at[i + 1] - at[i], axis=1) / dt
    use = inside & (rate > 0.5) & np.isfinite(gyro_rate)
    if np.count_nonzero(use) < 5:
        return None
    return float(np.median(gyro_rate[use] / rate[use]))


def _same_sensor(log: FlightLog) -> bool:
    """Whether the log's attitude is the IMU's own (orientation or autopilot estimate)."""
    src = log.metadata.extra.get("attitude_source", {})
    return "attitude" in log and bool(src.get("same_sensor_as_imu", True))


def _check_gyro(log: FlightLog, res: GravityCheck, win: Windows | None) -> None:
    imu = log["imu"]
    t = column(imu, "t")
    w = [column(imu, c) for c in GYRO]
    res.gyro_max = float(np.nanmax(row_norm(imu, GYRO))) if len(t) else math.nan
    if _same_sensor(log):
        res.gyro_to_attitude_rate = _attitude_rate_ratio(log)
    pairs = (0, 0)
    if len(t) >= 10 and win is not None:
        still = win.mask(GYRO_STILL * math.degrees(1.0))  # still in either unit
        pairs = still_pairs(t, [column(imu, c) for c in ACC], w, still)
    unit = judge(res.gyro_to_attitude_rate, pairs, saturation(w), res.gyro_max)
    res.gyro_unit = unit.to_dict()
    if unit.verdict == "deg/s":
        res.warnings.append(
            f"the gyro looks like deg/s (confidence {unit.confidence}: "
            f'{"; ".join(unit.evidence)}); set gyro unit = "deg/s" in the map'
        )


def gravity_self_test(log: FlightLog) -> GravityCheck:
    """Run the checks of the module docstring on ``log`` (no side effects)."""
    res = GravityCheck()
    if "imu" not in log:
        return res
    imu = log["imu"]
    win = windows(imu) if len(imu) else None
    still = win.mask() if win is not None else np.zeros(0, dtype=bool)
    t = column(imu, "t")[still]
    acc = np.column_stack([column(imu, c)[still] for c in ACC])  # the still rows alone
    res.still_seconds = _still_windows(win, still, t, float(imu["t"].iloc[0])) * WINDOW
    if len(t) > MAX_SAMPLES:
        keep = slice(None, None, len(t) // MAX_SAMPLES + 1)
        t, acc = t[keep], acc[keep]
    if len(acc):
        norms = row_norms(acc)
        res.acc_norm = float(np.median(norms))
        m = acc.mean(axis=0)
        res.body_mean = (float(m[0]), float(m[1]), float(m[2]))
        _check_norm(res, norms)
        _check_vertical(log, res, t, acc)
    _check_gyro(log, res, win)
    return res


def _still_windows(
    win: Windows | None, still: npt.NDArray[np.bool_], t: FloatArray, t0: float
) -> float:
    """How many windows hold still samples (``t``: their times [s]; ``t0``: the first)."""
    if win is not None and len(t):
        b = win.bins[still]  # the windows of the still samples, floor((t - t0) / WINDOW)
        if (b[1:] >= b[:-1]).all():  # time-ordered: count the changes, no sort
            return float(1 + np.count_nonzero(b[1:] != b[:-1]))
    return float(len(np.unique(np.floor((t - t0) / WINDOW))))


def check_log(log: FlightLog) -> GravityCheck:
    """:func:`gravity_self_test`, with its warnings appended to the log's metadata."""
    res = gravity_self_test(log)
    for w in res.warnings:
        log.warn(f"gravity self-test: {w}")
    log.metadata.extra["gravity_self_test"] = res.to_dict()
    return res
