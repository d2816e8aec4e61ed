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

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import Trace
from controller.events import Anomaly
from flightlog.log.columns import BLOCK, column, row_dot_next, row_norm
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


def _turn_angles(att: Any) -> FloatArray:
    """``(N-1,)`` rotation angle [rad] between consecutive unit quaternions (either sign)
    of the attitude stream ``att``."""
    d = np.abs(row_dot_next(att, ("q_w", "q_x", "q_y", "q_z")))
    angle: FloatArray = 2.0 * np.arccos(np.clip(d, 0.0, 1.0, out=d), out=d)
    return angle


def _gyro_bound(t_att: FloatArray, t_imu: FloatArray, rate: FloatArray) -> FloatArray:
    """``(N-1,)`` largest |Omega| [rad/s] over each attitude interval, one sample margin.

    Computed for :data:`~flightlog.log.columns.BLOCK` intervals at a time: the
    block's reduction runs over the slice of ``rate`` its samples span, which gives
    each interval the maximum the whole array gives it."""
    n, m = len(rate), len(t_att)
    out = np.empty(max(m - 1, 0), np.float64)
    for i in range(0, m - 1, BLOCK):
        j = min(i + BLOCK, m - 1)
        idx = np.searchsorted(t_imu, t_att[i : j + 1], side="left")  # first sample at/after
        b = np.clip(idx, 0, n - 1)
        lo, hi = int(b.min()), int(b.max())
        # rate[b_k : b_k+1], or rate[b_k] when that is empty
        inside = np.maximum.reduceat(rate[lo : hi + 1], b - lo)[:-1]
        before = rate[np.clip(idx[:-1] - 1, 0, n - 1)]
        after = rate[b[1:]]
        np.maximum(np.maximum(inside, before, out=inside), after, out=out[i:j])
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
    rate = np.nan_to_num(row_norm(imu, ("gyro_x", "gyro_y", "gyro_z")), nan=0.0, copy=False)
    angle = _turn_angles(att)
    dt = np.diff(t_att)
    w_max = _gyro_bound(t_att, t_imu, rate)
    allowed = w_max * dt
    bad = np.flatnonzero(np.isfinite(angle) & (angle > JUMP_FACTOR * allowed + JUMP_MARGIN))
    if len(bad) > SHOWN_JUMPS:
        bad = np.sort(bad[np.argsort(-angle[bad])[:SHOWN_JUMPS]])
    gap = dt > GAP_FACTOR * float(np.median(dt)) if len(dt) else np.zeros(0, dtype=bool)
    return tuple(
        Anomaly(
            float(t_att[k + 1]),
            "logging gap",
            f"no attitude logged for {dt[k]:.3f} s (from {t_att[k]:.3f} s); the attitude "
            f"differs by {np.degrees(angle[k]):.0f} deg across the gap: a gap in the log, not "
            "a turn; the controller's q, q_r and error step across it",
        )
        if gap[k]
        else Anomaly(
            float(t_att[k + 1]),
            "attitude jump",
            f"the logged attitude turns {np.degrees(angle[k]):.0f} deg in {dt[k] * 1e3:.0f} ms "
            f"while the gyro reads at most {w_max[k]:.2f} rad/s ({np.degrees(allowed[k]):.1f} "
            "deg in that time): an estimator jump, not motion; the controller's q, q_r and "
            "error jump with it",
        )
        for k in bad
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
