"""Attitude from an IMU alone: a complementary filter on the unit quaternions.

Used when a log has no attitude stream (SPEC section 4).  The gyro is integrated
(``q <- q (x) exp(Omega dt / 2)``, the mean of the two bracketing samples'
rates), and after every step the estimate is turned a fraction of the way
toward the tilt the accelerometer shows: with ``v = q* (x) e3 (x) q`` the world
up axis in the body as estimated and ``a_hat = a/|a|`` as measured (specific
force points up at rest), the body rotates by ``alpha`` times the shortest arc
taking ``a_hat`` to ``v``, with

    alpha = min(1, trust(|a|) dt / tau).

So tilt errors decay with time constant ``tau`` while the accelerometer is
trusted, and the correction axis ``a_hat x v`` is horizontal in the world:
**yaw comes from the gyro only** (it drifts with the gyro bias).  The trust
falls from 1 to 0 as ``| |a| - g | / g`` goes from ``trust_full`` to
``trust_zero``, so in free fall (``|a| ~ 0``), at impacts and during hand
pushes (``|a|`` of 2 g and more) the filter runs on the gyro alone and is not
dragged toward a false "up".  An optional bias integrator (``tau_bias``)
learns a constant gyro bias from the same correction (Mahony's integral term).

The loop is compiled with numba and uses :mod:`controller.quaternion`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller.jit import jit
from controller.params import G
from controller.quaternion import (
    Quat,
    axis_angle,
    from_axis_angle,
    qmul,
    qnormalize,
    rotate,
    shortest_arc,
)
from controller.rows import row_norms

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class FilterGains:
    """Gains of :func:`estimate_attitude`.

    Attributes
    ----------
    tau : tilt-correction time constant [s]: a tilt error decays as exp(-t/tau)
        while the accelerometer is trusted.  1 s lets the gyro carry fast
        motion and averages out most of the specific force of short pushes.
    trust_full : relative deviation ``| |a| - g | / g`` up to which the
        accelerometer is fully trusted (0.1: within about 1 m/s^2 of g).
    trust_zero : relative deviation from which it is not trusted at all (0.3;
        free fall is 1.0, a 2 g push 1.0, a hover in vibration stays near 0).
    tau_bias : time constant of the gyro-bias integrator [s]; 0 switches it off
        (the default: most drivers remove the bias, and a wrong bias estimate
        learnt during a long push is worse than none).
    init_time : the initial tilt is the mean accelerometer direction over the
        trusted samples of the first ``init_time`` seconds [s].
    g : gravity [m/s^2] the trust is measured against.
    """

    tau: float = 1.0
    trust_full: float = 0.1
    trust_zero: float = 0.3
    tau_bias: float = 0.0
    init_time: float = 0.5
    g: float = G

    def __post_init__(self) -> None:
        if not self.tau > 0:
            raise ValueError(f"tau must be > 0 s, got {self.tau}")
        if not 0 <= self.trust_full < self.trust_zero:
            raise ValueError("need 0 <= trust_full < trust_zero")
        if self.tau_bias < 0:
            raise ValueError(f"tau_bias must be >= 0 s (0 = off), got {self.tau_bias}")


def accelerometer_trust(acc_norm: npt.ArrayLike, gains: FilterGains | None = None) -> FloatArray:
    """Weight in [0, 1] given to the accelerometer at each ``|a|`` [m/s^2] (0 for NaN)."""
    k = gains or FilterGains()
    dev = np.abs(np.asarray(acc_norm, dtype=np.float64) - k.g) / k.g
    w = (k.trust_zero - dev) / (k.trust_zero - k.trust_full)
    return np.nan_to_num(np.clip(w, 0.0, 1.0), nan=0.0)


@jit
def _tilt_correction(q: Quat, a: tuple[float, float, float], alpha: float) -> Quat:
    """``q`` turned by ``alpha`` of the shortest arc that brings its up axis onto ``a``."""
    v = rotate((q[0], -q[1], -q[2], -q[3]), (0.0, 0.0, 1.0))  # world up in the body
    arc = shortest_arc(a, v, (1.0, 0.0, 0.0))
    phi = axis_angle(arc)
    return qnormalize(qmul(q, from_axis_angle((alpha * phi[0], alpha * phi[1], alpha * phi[2]))))


@jit
def _run(
    t: FloatArray,
    acc: FloatArray,
    gyro: FloatArray,
    trust: FloatArray,
    q0: FloatArray,
    tau: float,
    tau_bias: float,
) -> FloatArray:
    n = t.shape[0]
    out = np.empty((n, 4))
    q = (q0[0], q0[1], q0[2], q0[3])
    bx, by, bz = 0.0, 0.0, 0.0
    for i in range(n):
        if i > 0:
            dt = t[i] - t[i - 1]
            wx = 0.5 * (gyro[i, 0] + gyro[i - 1, 0]) + bx
            wy = 0.5 * (gyro[i, 1] + gyro[i - 1, 1]) + by
            wz = 0.5 * (gyro[i, 2] + gyro[i - 1, 2]) + bz
            if dt > 0.0 and np.isfinite(wx + wy + wz):
                q = qnormalize(qmul(q, from_axis_angle((wx * dt, wy * dt, wz * dt))))
            if trust[i] > 0.0 and dt > 0.0:
                nrm = np.sqrt(acc[i, 0] ** 2 + acc[i, 1] ** 2 + acc[i, 2] ** 2)
                a = (acc[i, 0] / nrm, acc[i, 1] / nrm, acc[i, 2] / nrm)
                alpha = min(1.0, trust[i] * dt / tau)
                if tau_bias > 0.0:
                    v = rotate((q[0], -q[1], -q[2], -q[3]), (0.0, 0.0, 1.0))
                    k = trust[i] * dt / (tau * tau_bias)
                    bx += k * (a[1] * v[2] - a[2] * v[1])
                    by += k * (a[2] * v[0] - a[0] * v[2])
                    bz += k * (a[0] * v[1] - a[1] * v[0])
                q = _tilt_correction(q, a, alpha)
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = q
    return out


def initial_attitude(
    t: FloatArray, acc: FloatArray, trust: FloatArray, init_time: float
) -> tuple[float, float, float, float]:
    """Attitude whose up axis matches the mean trusted accelerometer direction early on."""
    early = (t - t[0] <= init_time) & (trust >= 0.99)
    if early.any():
        m = acc[early].mean(axis=0)
    elif (trust > 0.0).any():
        m = acc[int(np.argmax(trust > 0.0))]
    else:
        return (1.0, 0.0, 0.0, 0.0)
    a = m / np.linalg.norm(m)
    q: Quat = shortest_arc(
        (float(a[0]), float(a[1]), float(a[2])), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)
    )
    return q


def estimate_attitude(
    imu: pd.DataFrame,
    gains: FilterGains | None = None,
    q0: tuple[float, float, float, float] | None = None,
) -> pd.DataFrame:
    """Attitude stream ``(t, q_w, q_x, q_y, q_z)`` from an IMU stream, one row per IMU sample.

    Parameters
    ----------
    imu : canonical IMU stream (``t`` [s], ``acc_*`` [m/s^2, specific force,
        FLU], ``gyro_*`` [rad/s]).
    gains : filter gains (:class:`FilterGains` defaults).
    q0 : initial attitude (body FLU -> world ENU); by default level as the
        accelerometer shows it, with an arbitrary (shortest-arc) yaw.

    Returns
    -------
    DataFrame with the IMU's ``t`` and unit quaternions, scalar first.
    """
    k = gains or FilterGains()
    t = imu["t"].to_numpy(dtype=np.float64)
    acc = np.ascontiguousarray(imu[["acc_x", "acc_y", "acc_z"]].to_numpy(dtype=np.float64))
    gyro = np.ascontiguousarray(imu[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(dtype=np.float64))
    if len(t) == 0:
        return pd.DataFrame({c: np.empty(0) for c in ("t", "q_w", "q_x", "q_y", "q_z")})
    trust = accelerometer_trust(row_norms(acc), k)
    start = q0 if q0 is not None else initial_attitude(t, acc, trust, k.init_time)
    q = _run(t, acc, gyro, trust, np.asarray(start, dtype=np.float64), k.tau, k.tau_bias)
    # The stream's q columns are views of the filter's (N, 4) output, not copies: the
    # controller's inputs then take that array as it is (flightlog.log.columns.stacked),
    # 320 MB less at 10 M rows (on pandas 3, which keeps a frame's arrays).  Read-only,
    # so that nothing writes through the stream into the inputs (pandas refuses to set
    # values in place; replacing a column is fine).
    q.flags.writeable = False
    columns = {"t": t.copy(), **{f"q_{c}": q[:, j] for j, c in enumerate("wxyz")}}
    return pd.DataFrame(columns, copy=False)


def estimate_attitude_before(
    imu: pd.DataFrame,
    first: pd.Series,
    gains: FilterGains | None = None,
) -> pd.DataFrame:
    """Attitude at the IMU samples before a logged attitude starts, joining it without a jump.

    The filter runs *backward in time* from the first logged sample ``first``
    (``t, q_w, q_x, q_y, q_z``): time reversed and the gyro negated, since
    ``q(t) = q(t + dt) (x) exp(-Omega dt / 2)``; the accelerometer's tilt correction is
    the same either way.  So the estimate equals the logged attitude where it starts,
    and its yaw is the logged yaw carried back by the gyro.

    Returns
    -------
    DataFrame ``(t, q_w, q_x, q_y, q_z)`` of the IMU samples strictly before ``first.t``,
    in time order (empty when there are none).
    """
    t_first = float(first["t"])
    before = imu[imu["t"] < t_first]
    if before.empty:
        return pd.DataFrame({c: np.empty(0) for c in ("t", "q_w", "q_x", "q_y", "q_z")})
    rev = before.iloc[::-1].reset_index(drop=True)
    head = pd.DataFrame({c: [rev[c].iloc[0]] for c in rev.columns})  # the join, at t_first
    head["t"] = t_first
    rev = pd.concat([head, rev], ignore_index=True)
    back = rev.copy()
    back["t"] = t_first - rev["t"]
    for c in ("gyro_x", "gyro_y", "gyro_z"):
        back[c] = -rev[c]
    q0 = tuple(float(first[c]) for c in ("q_w", "q_x", "q_y", "q_z"))
    est = estimate_attitude(back, gains, q0=(q0[0], q0[1], q0[2], q0[3]))
    out = est.iloc[1:].iloc[::-1].reset_index(drop=True)
    out["t"] = before["t"].to_numpy()
    return out
