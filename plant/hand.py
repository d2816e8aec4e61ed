"""The thrower's hand and the pilot, as functions of time (compiled, from a packed scenario).

The hand is kinematic: it prescribes position, velocity, acceleration,
attitude and body rate, and the IMU reads that motion's specific force
``q* (x) (a + g e3) (x) q``.  Phases (times in the scenario vector ``sc``):

* on the ground until ``t_grab``, at the origin with the ground attitude;
* the grab: a minimum-jerk lift ``s(u) = 10u^3 - 15u^4 + 6u^5`` to the hold
  point in ``t_lift`` seconds, turning about a fixed axis to the hold attitude;
* held still until ``t_push``;
* optionally a knock while held (``jolt_*``): a horizontal (world x) there-and-back
  of ``jolt_duration`` seconds, ``x = h sin^2(pi u)`` with peak acceleration
  ``jolt_acc = 2 pi^2 h / T^2``; the accelerometer reads more than g and never
  less (``|a + g e3| >= g``), like the handling spikes of a real log;
* the push, ``push_duration`` seconds: acceleration ``push_acc * shape(u)``
  along ``push_direction`` (world), ``shape`` one of ``sin2`` (``sin^2(pi u)``,
  smooth at both ends), ``ramp`` (``u``, the flick: peak at release) or
  ``constant``; the body rate spins up about the fixed body axis of ``spin``
  as the velocity does, ``Omega = spin * S1(u) / S1(1)``, reaching ``spin`` at
  release; with ``spin_time`` longer than the push the spin-up instead starts
  ``spin_time`` before the release (the thrower turns the vehicle in the hand
  first), with the same shape over that longer window;
* release at ``t_push + push_duration`` with the motors wherever the
  controller has got them (the rigid body flies from the hand's state).

The pilot: ``q_usr`` composed with the joystick keyframes (roll, pitch, yaw
[rad], linearly interpolated, held outside), ``z_usr`` until ``t_land``, then a
descent at ``v_land`` to 0.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.params import G
from controller.quaternion import (
    Quat,
    Vec3,
    axis_angle,
    from_axis_angle,
    qconj,
    qmul,
    qpositive,
    rotate,
)
from plant import layout as X
from plant.leaf import leaf_jit

Array = npt.NDArray[np.float64]

# hand output layout
H_P = 0
H_V = 3
H_A = 6
H_Q = 9
H_W = 13
N_H = 16


@jit
def profile(code: float, u: float) -> tuple[float, float, float]:
    """Push shape ``s(u)`` and its first and second integrals ``S1(u)``, ``S2(u)``, u in [0, 1]."""
    if code == X.PROFILE_RAMP:
        return u, 0.5 * u * u, u * u * u / 6.0
    if code == X.PROFILE_CONSTANT:
        return 1.0, u, 0.5 * u * u
    s = math.sin(math.pi * u)
    c2 = math.cos(2.0 * math.pi * u)
    return (
        s * s,
        0.5 * u - math.sin(2.0 * math.pi * u) / (4.0 * math.pi),
        0.25 * u * u + (c2 - 1.0) / (8.0 * math.pi * math.pi),
    )


@jit
def _vec(sc: Array, i: int) -> Vec3:
    return (sc[i], sc[i + 1], sc[i + 2])


@jit
def _quat(sc: Array, i: int) -> Quat:
    return (sc[i], sc[i + 1], sc[i + 2], sc[i + 3])


@jit
def release_time(sc: Array) -> float:
    """When the hand lets go [s]."""
    if sc[X.SC_FROM_LOG] != 0.0:
        return float(sc[X.SC_T_RELEASE])
    return float(sc[X.SC_T_PUSH] + sc[X.SC_PUSH_DUR])


@jit
def _put(out: Array, i: int, v: Vec3) -> None:
    out[i] = v[0]
    out[i + 1] = v[1]
    out[i + 2] = v[2]


@jit
def _jolt(sc: Array, t: float, out: Array) -> None:
    """Add the knock (world x) to the hand's motion, if ``t`` is inside it."""
    a = sc[X.SC_JOLT_ACC]
    T = sc[X.SC_JOLT_DUR]
    u = (t - sc[X.SC_JOLT_T]) / T if T > 0.0 else -1.0
    if a == 0.0 or u < 0.0 or u >= 1.0:
        return
    h = a * T * T / (2.0 * math.pi * math.pi)  # x = h sin^2(pi u), peak acceleration a
    w = 2.0 * math.pi * u
    out[H_P] += h * 0.5 * (1.0 - math.cos(w))
    out[H_V] += h * math.pi * math.sin(w) / T
    out[H_A] += a * math.cos(w)


@leaf_jit
def hand_state(sc: Array, t: float, out: Array) -> int:
    """Fill ``out (N_H,)`` with the hand's p, v, a, q, Omega at ``t``; return the phase."""
    for i in range(N_H):
        out[i] = 0.0
    t_grab = sc[X.SC_T_GRAB]
    t_push = sc[X.SC_T_PUSH]
    hold_q = _quat(sc, X.SC_HOLD_Q)
    hold_p = _vec(sc, X.SC_HOLD_P)
    if t < t_grab:
        q = _quat(sc, X.SC_GROUND_Q)
        for k in range(4):
            out[H_Q + k] = q[k]
        return X.PHASE_GROUND
    T = sc[X.SC_T_LIFT]
    if t < t_grab + T:  # the grab: minimum-jerk lift and turn
        u = (t - t_grab) / T
        m = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        md = 30.0 * u * u * (1.0 - u) * (1.0 - u) / T
        mdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        q0 = _quat(sc, X.SC_GROUND_Q)
        phi = axis_angle(qpositive(qmul(qconj(q0), hold_q)))
        q = qmul(q0, from_axis_angle((phi[0] * m, phi[1] * m, phi[2] * m)))
        _put(out, int(H_P), (hold_p[0] * m, hold_p[1] * m, hold_p[2] * m))
        _put(out, int(H_V), (hold_p[0] * md, hold_p[1] * md, hold_p[2] * md))
        _put(out, int(H_A), (hold_p[0] * mdd, hold_p[1] * mdd, hold_p[2] * mdd))
        _put(out, int(H_W), (phi[0] * md, phi[1] * md, phi[2] * md))
        for k in range(4):
            out[H_Q + k] = q[k]
        return X.PHASE_HAND
    D = sc[X.SC_PUSH_DUR]
    u = min(max((t - t_push) / D, 0.0), 1.0)
    code = sc[X.SC_PUSH_PROFILE]
    s, s1, s2 = profile(code, u)
    s1_end = profile(code, 1.0)[1]
    A = sc[X.SC_PUSH_ACC]
    d = _vec(sc, X.SC_PUSH_DIR)
    spin = _vec(sc, X.SC_SPIN)
    if t >= t_push + D:
        s = 0.0
    T_s = sc[X.SC_SPIN_TIME]
    if T_s <= D:  # the spin-up is the push's
        ang = D * s2 / s1_end
        r = s1 / s1_end
    else:  # it starts T_s before the release, same shape
        us = min(max((t - (t_push + D - T_s)) / T_s, 0.0), 1.0)
        _, r1, r2 = profile(code, us)
        ang = T_s * r2 / s1_end
        r = r1 / s1_end
    q = qmul(hold_q, from_axis_angle((spin[0] * ang, spin[1] * ang, spin[2] * ang)))
    for k in range(3):
        out[H_P + k] = hold_p[k] + A * D * D * s2 * d[k]
        out[H_V + k] = A * D * s1 * d[k]
        out[H_A + k] = A * s * d[k]
        out[H_W + k] = spin[k] * r
    for k in range(4):
        out[H_Q + k] = q[k]
    _jolt(sc, t, out)
    return X.PHASE_HAND


@jit
def hand_specific_force(out: Array) -> Vec3:
    """What the IMU reads while the hand moves it: ``q* (x) (a + g e3) (x) q`` [m/s^2]."""
    q = (out[H_Q], out[H_Q + 1], out[H_Q + 2], out[H_Q + 3])
    return rotate(qconj(q), (out[H_A], out[H_A + 1], out[H_A + 2] + G))


@jit
def euler_to_quat(roll: float, pitch: float, yaw: float) -> Quat:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` as a unit quaternion (ZYX, SPEC section 1)."""
    qz = from_axis_angle((0.0, 0.0, yaw))
    qy = from_axis_angle((0.0, pitch, 0.0))
    qx = from_axis_angle((roll, 0.0, 0.0))
    return qmul(qmul(qz, qy), qx)


@jit
def pilot_reference(sc: Array, t: float) -> tuple[Quat, float]:
    """``(q_usr, z_usr)`` at ``t``: joystick keyframes on ``q_usr``; the landing descent."""
    z = sc[X.SC_Z_USR]
    if t > sc[X.SC_T_LAND]:
        z = max(z - sc[X.SC_V_LAND] * (t - sc[X.SC_T_LAND]), 0.0)
    q = _quat(sc, X.SC_Q_USR)
    n = int(sc[X.SC_N_KEYS])
    if n == 0:
        return q, z
    k0 = X.SC_KEYS
    if t <= sc[k0]:
        e = (sc[k0 + 1], sc[k0 + 2], sc[k0 + 3])
    elif t >= sc[k0 + 4 * (n - 1)]:
        j = k0 + 4 * (n - 1)
        e = (sc[j + 1], sc[j + 2], sc[j + 3])
    else:
        j = k0
        while sc[j + 4] < t:
            j += 4
        w = (t - sc[j]) / (sc[j + 4] - sc[j])
        e = (
            sc[j + 1] + w * (sc[j + 5] - sc[j + 1]),
            sc[j + 2] + w * (sc[j + 6] - sc[j + 2]),
            sc[j + 3] + w * (sc[j + 7] - sc[j + 3]),
        )
    return qmul(q, euler_to_quat(e[0], e[1], e[2])), z


def hand_series(sc: Array, t: npt.ArrayLike) -> Array:
    """The hand's state at each time of ``t`` as ``(N, N_H)`` (plots and tests)."""
    tt = np.asarray(t, dtype=np.float64).ravel()
    out = np.zeros((len(tt), N_H))
    for i, ti in enumerate(tt):
        hand_state(sc, float(ti), out[i])
    return out
