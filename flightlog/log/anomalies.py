"""Anomalies only the log can show: a logged attitude that turns faster than its gyro.

The controller's own anomalies (a launch without a throw, a handover before any
launch, a drop after the handover) are found in the Trace by
:class:`controller.events.Events`; this module adds the ones that need the
log's streams, as :class:`controller.events.Anomaly` entries that
:func:`flightlog.run.replay.replay_log` merges into the Trace's events (and its
metadata, so a saved Trace keeps them).

**Attitude jumps.**  Between two attitude samples ``dt`` apart the vehicle can
turn by at most ``max |Omega| dt``, with ``max |Omega|`` the largest gyro rate
over the interval (one IMU sample of margin either side).  A logged attitude
that turns by more than :data:`JUMP_FACTOR` times that plus :data:`JUMP_MARGIN`
did not come from motion: an estimator reset, a magnetometer correction, a
timestamp mix-up.  The AR.Drone bag's on-board estimate jumps 113 deg in 16 ms
at 8.74 s while its gyro reads under 2 rad/s (1.7 deg allowed).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np
import numpy.typing as npt

from controller import Trace
from controller.events import Anomaly
from flightlog.log.columns import BLOCK, column, dot_next, row_norm
from flightlog.log.types import FlightLog
from flightlog.log.verdict import Verdict, motor_state

FloatArray = npt.NDArray[np.float64]

JUMP_FACTOR = 2.0
"""Slack on the gyro's bound: rate noise, a gyro and an attitude not sampled together."""

JUMP_MARGIN = np.radians(10.0)
"""[rad] Jumps smaller than this are never reported (quantisation, filter corrections)."""

GAP_FACTOR = 5.0
"""An attitude interval longer than this many median steps is a gap in logging: the turn
across it is reported as a gap, not as a jump (log171: 16 deg across 2.1 s of no data)."""

SHOWN_JUMPS = 20
"""At most this many attitude jumps are listed (the largest, in time order)."""


def _turn_angles(q: Sequence[FloatArray]) -> FloatArray:
    """``(N-1,)`` rotation angle [rad] between consecutive unit quaternions (either sign),
    of the ``(N,)`` columns ``q`` (``q_w, q_x, q_y, q_z``)."""
    d = np.abs(dot_next(q))
    angle: FloatArray = 2.0 * np.arccos(np.clip(d, 0.0, 1.0, out=d), out=d)
    return angle


def _gyro_bounds(
    t_att: FloatArray, t_imu: FloatArray, rate: FloatArray
) -> Iterator[tuple[int, FloatArray]]:
    """Largest |Omega| [rad/s] over each attitude interval, one sample margin: ``(i, w)``
    for :data:`~flightlog.log.columns.BLOCK` intervals at a time, ``w[k]`` the bound of
    interval ``i + k``.

    A block's reduction runs over the slice of ``rate`` its samples span, which gives
    each interval the maximum the whole array gives it."""
    n, m = len(rate), len(t_att)
    for i in range(0, m - 1, BLOCK):
        j = min(i + BLOCK, m - 1)
        idx = np.searchsorted(t_imu, t_att[i : j + 1], side="left")  # first sample at/after
        b = np.clip(idx, 0, n - 1)
        lo, hi = int(b.min()), int(b.max())
        # rate[b_k : b_k+1], or rate[b_k] when that is empty
        inside = np.maximum.reduceat(rate[lo : hi + 1], b - lo)[:-1]
        np.maximum(inside, rate[np.clip(idx[:-1] - 1, 0, n - 1)], out=inside)  # before
        yield i, np.maximum(inside, rate[b[1:]], out=inside)  # after


def _gyro_bound(t_att: FloatArray, t_imu: FloatArray, rate: FloatArray) -> FloatArray:
    """``(N-1,)`` largest |Omega| [rad/s] over each attitude interval (:func:`_gyro_bounds`)."""
    out = np.empty(max(len(t_att) - 1, 0), np.float64)
    for i, w in _gyro_bounds(t_att, t_imu, rate):
        out[i : i + len(w)] = w
    return out


def attitude_jumps(log: FlightLog) -> tuple[Anomaly, ...]:
    """Logged attitude steps larger than the gyro allows (see the module docstring)."""
    if "attitude" not in log or "imu" not in log:
        return ()
    att, imu = log["attitude"], log["imu"]
    if len(att) < 2 or len(imu) < 1:
        return ()
    t_att = column(att, "t")
    t_imu = column(imu, "t")
    median = float(np.median(np.diff(t_att)))  # (before the other long arrays)
    quat = [column(att, c) for c in ("q_w", "q_x", "q_y", "q_z")]
    rate = np.nan_to_num(row_norm(imu, ("gyro_x", "gyro_y", "gyro_z")), nan=0.0, copy=False)
    # a block of intervals at a time: on a long log, the turn, the bound and their test
    # are temporaries of a block, and only the intervals that fail are kept
    found: list[tuple[npt.NDArray[np.intp], FloatArray, FloatArray, FloatArray, FloatArray]] = []
    for i, w in _gyro_bounds(t_att, t_imu, rate):
        rows = slice(i, i + len(w) + 1)
        turn = _turn_angles([x[rows] for x in quat])
        step = np.diff(t_att[rows])
        bound = w * step
        k = np.flatnonzero(np.isfinite(turn) & (turn > JUMP_FACTOR * bound + JUMP_MARGIN))
        found.append((k + i, turn[k], step[k], w[k], bound[k]))
    del rate
    bad = np.concatenate([f[0] for f in found])
    angle, dt, w_max, allowed = (np.concatenate([f[c] for f in found]) for c in range(1, 5))
    if len(bad) > SHOWN_JUMPS:  # (bad increases: its positions sort as its values)
        keep = np.sort(np.argsort(-angle)[:SHOWN_JUMPS])
        bad = bad[keep]
        angle, dt, w_max, allowed = (x[keep] for x in (angle, dt, w_max, allowed))
    gap = dt > GAP_FACTOR * median
    return tuple(
        Anomaly(
            float(t_att[k + 1]),
            "logging gap",
            f"no attitude logged for {dt[j]:.3f} s (from {t_att[k]:.3f} s); the attitude "
            f"differs by {np.degrees(angle[j]):.0f} deg across the gap: a gap in the log, not "
            "a turn; the controller's q, q_r and error step across it",
        )
        if gap[j]
        else Anomaly(
            float(t_att[k + 1]),
            "attitude jump",
            f"the logged attitude turns {np.degrees(angle[j]):.0f} deg in {dt[j] * 1e3:.0f} ms "
            f"while the gyro reads at most {w_max[j]:.2f} rad/s ({np.degrees(allowed[j]):.1f} "
            "deg in that time): an estimator jump, not motion; the controller's q, q_r and "
            "error jump with it",
        )
        for j, k in enumerate(bad)
    )


def log_anomalies(log: FlightLog) -> tuple[Anomaly, ...]:
    """Every anomaly this module finds in ``log``, in time order."""
    return tuple(sorted(attitude_jumps(log), key=lambda a: a.t))


def explain_anomalies(trace: Trace, log: FlightLog, verdict: Verdict) -> Trace:
    """``trace`` with the controller's anomalies worded by what the log shows.

    The controller only sees its own switches: it calls a free fall with gamma_mu
    low "motors off" and a launch with no fall after it "not a throw".  The log
    may know better: its motor outputs (running during the fall: a fall under
    power) and its verdict (:func:`flightlog.log.verdict.judge`).  The worded texts are
    kept in ``metadata["anomaly_texts"]`` so a saved Trace reads the same.
    """
    ev = trace.events
    motors = motor_state(log)
    out = []
    for a in ev.anomalies:
        text = a.text
        if a.kind == "fall with motors off" and motors.running(a.t, a.t + 0.1):
            text = (
                "a free fall (gamma_a < 0.5) while the log's motor outputs are running: a fall "
                "under power (the flight's own motors on), not a drop with the motors off; "
                f"{a.text.split('(')[1].split(')')[0]}: the replayed controller would not have "
                "started its motors"
            )
        elif a.kind == "launch without a throw" and not verdict.is_throw:
            text = f"{a.text}; the log is a {verdict.kind}, not a throw"
        out.append(Anomaly(a.t, a.kind, text))
    meta = dict(trace.metadata)
    meta["anomaly_texts"] = [x.to_dict() for x in out]
    return replace(trace, events=replace(ev, anomalies=tuple(out)), metadata=meta)


def reworded(trace: Trace) -> Trace:
    """A Trace read back from a file, with the anomaly texts it was saved with."""
    saved = trace.metadata.get("anomaly_texts")
    if not saved:
        return trace
    texts = {(round(float(d["t"]), 9), d["kind"]): d["text"] for d in saved}
    out = tuple(
        Anomaly(a.t, a.kind, texts.get((round(a.t, 9), a.kind), a.text))
        for a in trace.events.anomalies
    )
    return replace(trace, events=replace(trace.events, anomalies=out))
