"""Is the gyro in rad/s?  Independent pieces of evidence, weighed, with a confidence.

A gyro read in the wrong unit is off by 57.3 (deg/s taken as rad/s); any
single hint of it also fires on good data (a vibrating IMU's peaks, another
sensor's attitude).  So each test below votes ``rad/s``, ``deg/s`` or nothing,
and a warning needs a ``deg/s`` vote that no other test contradicts:

* **attitude** -- the gyro integrated over the intervals between attitude
  samples against the rotation of *the same sensor's* attitude (its own
  orientation, or the autopilot's estimate from that IMU; never wheel odometry
  or motion capture).  A ratio near 1 votes rad/s, near 57.3 deg/s.
* **still segments** -- between two still segments the accelerometer shows how
  the body turned relative to gravity; the gyro integrated between them must
  predict that change.  Each hypothesis is tried (as given, and x pi/180); a
  pair that tells them apart (errors differ by more than 10 deg, the better
  fitting within 15 deg) is a vote; a deg/s vote also needs the accelerometer
  to have seen the turn (over 20 deg), since a gyro shrunk 57-fold predicts no
  turn and so fits every pair that ends as it began.  Needs no attitude at all.
* **saturation** -- a gyro clipping at its full scale shows a plateau: several
  samples at the same extreme value.  At +-125...4000 deg/s expressed in rad/s
  it votes rad/s; at the same numbers as they stand (250, 2000, ...) deg/s.
* **range** -- over 70 "rad/s" (+-4000 deg/s, beyond MEMS gyros) is a weak
  deg/s hint: shown only when nothing else speaks.

Confidence: ``high`` when two independent tests vote deg/s, ``medium`` for
one of attitude / still segments / saturation, ``low`` for the range alone.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import from_axis_angle, qmul, qnormalize, rotate

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
DEG = math.pi / 180.0
FULL_SCALES_DPS = (125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0)
RANGE_LIMIT = 4000.0 * DEG
"""|gyro| above this [rad/s] is beyond any MEMS gyro's range."""
PAIR_SPLIT_DEG = 10.0
PAIR_FIT_DEG = 15.0


@dataclass
class GyroUnit:
    """The verdict: ``"rad/s"``, ``"deg/s"`` or ``"unknown"``, how sure, and why."""

    verdict: str = "unknown"
    confidence: str = "none"
    evidence: list[str] = field(default_factory=list)
    votes: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "verdict": self.verdict,
            "confidence": self.confidence,
            "evidence": list(self.evidence),
            "votes": dict(self.votes),
        }


@jit
def _orientations_at(t: F64, gx: F64, gy: F64, gz: F64, scale: float, at: I64) -> F64:
    """Body orientation relative to the first sample, integrating ``scale * gyro``, at the
    samples ``at`` (increasing; repeats allowed), ``(len(at), 4)``: only those rows kept,
    not ``(n, 4)`` (320 MB of a 10 M-sample log)."""
    n, m = t.shape[0], at.shape[0]
    out = np.empty((m, 4))
    q = (1.0, 0.0, 0.0, 0.0)
    j = 0
    while j < m and at[j] == 0:
        out[j, 0], out[j, 1], out[j, 2], out[j, 3] = q
        j += 1
    for i in range(1, n):
        if j >= m:
            break
        dt = t[i] - t[i - 1]
        wx = 0.5 * (gx[i] + gx[i - 1]) * scale * dt
        wy = 0.5 * (gy[i] + gy[i - 1]) * scale * dt
        wz = 0.5 * (gz[i] + gz[i - 1]) * scale * dt
        if np.isfinite(wx + wy + wz) and dt > 0.0:
            q = qnormalize(qmul(q, from_axis_angle((wx, wy, wz))))
        while j < m and at[j] == i:
            out[j, 0], out[j, 1], out[j, 2], out[j, 3] = q
            j += 1
    return out


def _kernel_column(a: F64) -> F64:
    """``a`` as a C-contiguous, read-only float64 column (one type for the kernel)."""
    c = np.ascontiguousarray(a, dtype=np.float64)
    if c.flags.writeable:
        c = c.view()
        c.flags.writeable = False
    return c


@jit
def _predicted_up(qa: F64, qb: F64, up_a: F64) -> F64:
    """Gravity directions at B predicted from A's and the integrated turn A -> B (rows)."""
    out = np.empty_like(up_a)
    for i in range(qa.shape[0]):
        rel = qmul(
            (qa[i, 0], -qa[i, 1], -qa[i, 2], -qa[i, 3]), (qb[i, 0], qb[i, 1], qb[i, 2], qb[i, 3])
        )
        v = rotate((rel[0], -rel[1], -rel[2], -rel[3]), (up_a[i, 0], up_a[i, 1], up_a[i, 2]))
        out[i, 0], out[i, 1], out[i, 2] = v
    return out


def _runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """[start, end) index ranges of consecutive True."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True))


def _angle(a: F64, b: F64) -> F64:
    cos = np.sum(a * b, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    out: F64 = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return out


def column_means(cols: Sequence[F64], lo: int, hi: int) -> F64:
    """The mean of each column over rows ``lo:hi``, as numpy reduces a column (the bits of
    ``mean(axis=0)`` over those rows of a column-major ``(N, k)`` array, as the importers'
    frames gave; a row-major one sums in another order)."""
    return np.array([c[lo:hi].mean() for c in cols])


def still_pairs(
    t: F64, acc: Sequence[F64], gyro: Sequence[F64], still: npt.NDArray[np.bool_]
) -> tuple[int, int]:
    """Votes (rad/s, deg/s) of consecutive still segments (see the module docstring);
    ``acc`` and ``gyro``: the x, y, z columns.

    The turn is integrated from the last samples of one segment to the first of the next
    (so a gyro bias has only the motion's own duration to drift), and a pair counts only
    when some hypothesis or the accelerometer sees a turn of more than 20 deg.
    """
    runs = [(a, b) for a, b in _runs(still) if b - a >= 3]
    if len(runs) < 2:
        return 0, 0
    k = 10  # samples averaged at each end of a segment
    ends = np.array([b - 1 for _, b in runs[:-1]])
    starts = np.array([a for a, _ in runs[1:]])
    up_a = np.array([column_means(acc, max(a, b - k), b) for a, b in runs[:-1]])
    up_b = np.array([column_means(acc, a, min(b, a + k)) for a, b in runs[1:]])
    at = np.concatenate([ends, starts]).astype(np.int64)
    order = np.argsort(at, kind="stable")
    where = np.empty(len(at), np.intp)
    where[order] = np.arange(len(at))  # row of each of ends, starts in the kernel's output
    tk, gx, gy, gz = (_kernel_column(c) for c in (t, *gyro))
    errs, turns = [], [_angle(up_a, up_b)]
    for scale in (1.0, DEG):
        q = _orientations_at(tk, gx, gy, gz, scale, at[order])
        pred = _predicted_up(q[where[: len(ends)]], q[where[len(ends) :]], up_a)
        errs.append(_angle(pred, up_b))
        turns.append(_angle(pred, up_a))
    e_rad, e_deg = errs
    seen = np.max(np.vstack(turns), axis=0) > 2 * PAIR_SPLIT_DEG
    split = np.abs(e_rad - e_deg) > PAIR_SPLIT_DEG
    fits = np.minimum(e_rad, e_deg) < PAIR_FIT_DEG
    use = seen & split & fits
    # The deg/s reading shrinks every turn 57-fold, so it "fits" any pair the vehicle
    # ends as it began (a throw caught level, a log's splice, thrust along body z while
    # it tumbles): it votes only for a turn the accelerometer itself saw.
    acc_turned = turns[0] > 2 * PAIR_SPLIT_DEG
    return int(np.sum(use & (e_rad < e_deg))), int(np.sum(use & acc_turned & (e_deg < e_rad)))


def saturation(gyro: Sequence[F64]) -> tuple[str, float] | None:
    """(unit, full scale as logged) of a clipping plateau on some axis (``gyro``: the x,
    y, z columns), None without one."""
    for axis in gyro:
        col = axis[np.isfinite(axis)]
        if len(col) < 10:
            continue
        top = float(np.max(np.abs(col)))
        if top == 0.0 or np.count_nonzero(np.abs(col) >= top * (1 - 1e-6)) < 3:
            continue
        for dps in FULL_SCALES_DPS:
            if abs(top / (dps * DEG) - 1.0) < 0.03:
                return "rad/s", top
            if abs(top / dps - 1.0) < 0.03:
                return "deg/s", top
    return None


def judge(
    ratio: float | None,
    pairs: tuple[int, int],
    clip: tuple[str, float] | None,
    gyro_max: float,
) -> GyroUnit:
    """Weigh the votes (module docstring); ``ratio`` is gyro / same-sensor attitude rate."""
    res = GyroUnit()
    if ratio is not None:
        if abs(ratio / math.degrees(1.0) - 1.0) < 0.2:
            res.votes["attitude"] = "deg/s"
            res.evidence.append(
                f"the gyro turns {ratio:.1f} x faster than the same sensor's attitude"
            )
        elif 0.5 < ratio < 2.0:
            res.votes["attitude"] = "rad/s"
            res.evidence.append(f"the gyro agrees with the same sensor's attitude ({ratio:.2f} x)")
    rad, deg = pairs
    if rad + deg:
        if deg >= 2 and deg >= 4 * rad:
            res.votes["still segments"] = "deg/s"
        elif rad >= 1 and rad >= 4 * deg:
            res.votes["still segments"] = "rad/s"
        res.evidence.append(
            f"between still segments the accelerometer's turn fits the gyro read as rad/s "
            f"{rad} time(s), as deg/s {deg} time(s)"
        )
    if clip is not None:
        res.votes["saturation"] = clip[0]
        res.evidence.append(f"the gyro clips at {clip[1]:.4g}, a full scale in {clip[0]}")
    strong = set(res.votes.values())
    if "rad/s" in strong:
        res.verdict, res.confidence = ("rad/s", "high" if len(res.votes) > 1 else "medium")
        return res
    n_deg = list(res.votes.values()).count("deg/s")
    if n_deg:
        res.verdict, res.confidence = "deg/s", "high" if n_deg > 1 else "medium"
    elif gyro_max > RANGE_LIMIT:
        res.verdict, res.confidence = "deg/s", "low"
        res.evidence.append(f"|gyro| reaches {gyro_max:.0f}, beyond a +-4000 deg/s gyro in rad/s")
    return res
