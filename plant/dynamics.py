"""The quadrotor as a 6-DOF rigid body with four rotors, integrated by fixed-step RK4.

Model (the paper's (4) extended to the full translational dynamics, SPEC section 3)::

    p_dot     = v                                          world ENU [m/s]
    v_dot     = (q (x) F_b (x) q*) / m - g e3               F_b = F e3 + D_b
    q_dot     = 1/2 q (x) Omega                            (4)
    J Omega_dot = tau - Omega x J Omega                    (4), gyroscopic term
    w_i_dot   = (w_cmd_i - w_i) / tau_motor                first-order rotor lag

with rotor thrust ``f_i = k_f w_i^2``, total thrust ``F = sum f_i`` along body
z, torques from the airframe geometry (the same ``A`` as the controller's mixer
(42): ``tau_x = sum y_i f_i``, ``tau_y = -sum x_i f_i``, yaw reaction
``tau_z = -sum spin_i c_tau f_i``) and linear drag ``D_b = -diag(drag) v_b`` in
body axes.  Rotor inertia (its gyroscopic and spin-up reaction torques) is not
modelled: the airframe has no value for it.

``pp`` is a plant parameter vector (:mod:`plant.layout`); ``x`` a state vector
``(N_X,)``.  :func:`rk4_step` is the only integrator; the batched
:func:`step_many` and every closed-loop runner call it.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from controller.jit import jit, parallel_jit
from controller.quaternion import Quat, Vec3, qconj, qmul, rotate
from plant import layout as X
from plant.leaf import leaf_jit

Array = npt.NDArray[np.float64]
Motors = tuple[float, float, float, float]

MODE_FLIGHT = 0
MODE_MOTORS_ONLY = 1  # held by the hand or resting: only the rotors evolve


@jit
def _v(x: Array) -> Vec3:
    return (x[X.X_V], x[X.X_V + 1], x[X.X_V + 2])


@jit
def _q(x: Array) -> Quat:
    return (x[X.X_Q], x[X.X_Q + 1], x[X.X_Q + 2], x[X.X_Q + 3])


@jit
def _m(x: Array) -> Motors:
    return (x[X.X_M], x[X.X_M + 1], x[X.X_M + 2], x[X.X_M + 3])


@leaf_jit
def wrench(pp: Array, v: Vec3, q: Quat, m: Motors) -> tuple[Vec3, Vec3]:
    """:func:`body_wrench` of velocity ``v``, attitude ``q`` and rotor speeds ``m`` (scalars)."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    kf = pp[X.PP_KF]
    ctau = pp[X.PP_CTAU]
    for i in range(4):
        w = m[i]
        f = kf * w * abs(w)  # f = k_f w^2 (sign kept if a rotor ever ran backwards)
        fz += f
        tx += pp[X.PP_MXY + 2 * i + 1] * f  # y_i f_i
        ty -= pp[X.PP_MXY + 2 * i] * f  # -x_i f_i
        tz -= pp[X.PP_SPIN + i] * ctau * f  # yaw reaction
    vb = rotate(qconj(q), v)
    fx -= pp[X.PP_DRAG] * vb[0]
    fy -= pp[X.PP_DRAG + 1] * vb[1]
    fz -= pp[X.PP_DRAG + 2] * vb[2]
    return (fx, fy, fz), (tx, ty, tz)


@leaf_jit
def body_wrench(pp: Array, x: Array) -> tuple[Vec3, Vec3]:
    """Rotor and drag force in body axes [N] and rotor torque [N m] at state ``x``."""
    return wrench(pp, _v(x), _q(x), _m(x))


@jit
def specific_force(pp: Array, x: Array) -> Vec3:
    """What an ideal accelerometer reads in flight: ``F_b / m`` [m/s^2], body axes."""
    f, _ = body_wrench(pp, x)
    inv_m = pp[X.PP_INV_MASS]
    return (f[0] * inv_m, f[1] * inv_m, f[2] * inv_m)


@jit
def _flight_derivative(pp: Array, v: Vec3, q: Quat, w: Vec3, m: Motors, cmd: Motors,
                       wr: tuple[Vec3, Vec3]) -> tuple[Vec3, Vec3, Quat, Vec3, Motors]:  # fmt: skip
    """``x_dot`` in flight as ``(p_dot, v_dot, q_dot, Omega_dot, w_dot)``; ``wr`` the wrench at x.

    Commands ``cmd`` [rad/s] are already gated and clamped.
    """
    inv_tau = pp[X.PP_INV_TAU_M]
    dm = (
        (cmd[0] - m[0]) * inv_tau,  # rotor lag
        (cmd[1] - m[1]) * inv_tau,
        (cmd[2] - m[2]) * inv_tau,
        (cmd[3] - m[3]) * inv_tau,
    )
    f, tau = wr
    inv_m = pp[X.PP_INV_MASS]
    fw = rotate(q, f)
    dv = (fw[0] * inv_m, fw[1] * inv_m, fw[2] * inv_m - pp[X.PP_G])
    wx, wy, wz = w
    qd = qmul(q, (0.0, wx, wy, wz))
    dq = (0.5 * qd[0], 0.5 * qd[1], 0.5 * qd[2], 0.5 * qd[3])  # (4)
    jx, jy, jz = pp[X.PP_J], pp[X.PP_J + 1], pp[X.PP_J + 2]
    hx, hy, hz = jx * wx, jy * wy, jz * wz
    ix, iy, iz = pp[X.PP_INV_J], pp[X.PP_INV_J + 1], pp[X.PP_INV_J + 2]
    dw = (
        (tau[0] - (wy * hz - wz * hy)) * ix,  # (4): J W_dot = tau - W x J W
        (tau[1] - (wz * hx - wx * hz)) * iy,
        (tau[2] - (wx * hy - wy * hx)) * iz,
    )
    return v, dv, dq, dw, dm


@jit
def _rotor_derivative(pp: Array, m: Motors, cmd: Motors) -> Motors:
    inv_tau = pp[X.PP_INV_TAU_M]
    return (
        (cmd[0] - m[0]) * inv_tau,
        (cmd[1] - m[1]) * inv_tau,
        (cmd[2] - m[2]) * inv_tau,
        (cmd[3] - m[3]) * inv_tau,
    )


@jit
def _ax3(x: Vec3, h: float, k: Vec3) -> Vec3:
    return (x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2])


@jit
def _ax4(x: Quat, h: float, k: Quat) -> Quat:
    return (x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2], x[3] + h * k[3])


@jit
def _rk3(x: Vec3, h6: float, k1: Vec3, k2: Vec3, k3: Vec3, k4: Vec3) -> Vec3:
    return (
        x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
    )


@jit
def _rk4w(x: Quat, h6: float, k1: Quat, k2: Quat, k3: Quat, k4: Quat) -> Quat:
    return (
        x[0] + h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        x[1] + h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        x[2] + h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        x[3] + h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
    )


@leaf_jit
def rk4_flight(pp: Array, x: Array, cmd: Motors, dt: float, wr1: tuple[Vec3, Vec3]) -> None:
    """:func:`rk4_step` in :data:`MODE_FLIGHT`, given the wrench ``wr1`` at ``x`` (its first stage).

    The state lives in registers (tuples) through the four stages and is stored
    once: the array version re-read every stage from memory it could not prove
    unaliased (x, k1..k4, tmp), 310 ns of the closed loop's 540 ns a step in
    bench_sim (this one about 130 ns).  The arithmetic is the array version's,
    operation for operation (bit-identical); ``wr1`` lets the closed loop reuse the
    wrench it computed for the accelerometer at the same state.
    """
    p = (x[X.X_P], x[X.X_P + 1], x[X.X_P + 2])
    v = _v(x)
    q = _q(x)
    w = (x[X.X_W], x[X.X_W + 1], x[X.X_W + 2])
    m = _m(x)
    h2 = 0.5 * dt
    p1, v1, q1, w1, m1 = _flight_derivative(pp, v, q, w, m, cmd, wr1)
    sv, sq, sm = _ax3(v, h2, v1), _ax4(q, h2, q1), _ax4(m, h2, m1)
    sw = _ax3(w, h2, w1)
    p2, v2, q2, w2, m2 = _flight_derivative(pp, sv, sq, sw, sm, cmd, wrench(pp, sv, sq, sm))
    sv, sq, sm = _ax3(v, h2, v2), _ax4(q, h2, q2), _ax4(m, h2, m2)
    sw = _ax3(w, h2, w2)
    p3, v3, q3, w3, m3 = _flight_derivative(pp, sv, sq, sw, sm, cmd, wrench(pp, sv, sq, sm))
    sv, sq, sm = _ax3(v, dt, v3), _ax4(q, dt, q3), _ax4(m, dt, m3)
    sw = _ax3(w, dt, w3)
    p4, v4, q4, w4, m4 = _flight_derivative(pp, sv, sq, sw, sm, cmd, wrench(pp, sv, sq, sm))
    h6 = dt / 6.0
    pn = _rk3(p, h6, p1, p2, p3, p4)
    vn = _rk3(v, h6, v1, v2, v3, v4)
    qn = _rk4w(q, h6, q1, q2, q3, q4)
    wn = _rk3(w, h6, w1, w2, w3, w4)
    mn = _rk4w(m, h6, m1, m2, m3, m4)
    q2n = qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2
    s = 1.0 / math.sqrt(q2n)
    for k in range(3):
        x[X.X_P + k] = pn[k]
        x[X.X_V + k] = vn[k]
        x[X.X_W + k] = wn[k]
    for k in range(4):
        x[X.X_Q + k] = qn[k] * s
        x[X.X_M + k] = mn[k]


@leaf_jit
def rk4_rotors(pp: Array, x: Array, cmd: Motors, dt: float) -> None:
    """:func:`rk4_step` in :data:`MODE_MOTORS_ONLY`: the rotor entries alone (the body is held)."""
    m = _m(x)
    h2 = 0.5 * dt
    m1 = _rotor_derivative(pp, m, cmd)
    m2 = _rotor_derivative(pp, _ax4(m, h2, m1), cmd)
    m3 = _rotor_derivative(pp, _ax4(m, h2, m2), cmd)
    m4 = _rotor_derivative(pp, _ax4(m, dt, m3), cmd)
    mn = _rk4w(m, dt / 6.0, m1, m2, m3, m4)
    for k in range(4):
        x[X.X_M + k] = mn[k]


@jit
def rk4_step(pp: Array, x: Array, cmd: Motors, dt: float, mode: int) -> None:
    """Advance ``x`` in place by ``dt`` [s] (classical RK4, commands held); renormalise ``q``.

    Model (the module docstring): ``x_dot`` under rotor speed commands ``cmd``
    [rad/s] (already gated and clamped).  :data:`MODE_MOTORS_ONLY` leaves the
    rigid body still (its derivative is 0: the hand or the ground holds it), so
    only the rotor entries are integrated (the same arithmetic on them).
    """
    if mode == MODE_MOTORS_ONLY:
        rk4_rotors(pp, x, cmd, dt)
    else:
        rk4_flight(pp, x, cmd, dt, body_wrench(pp, x))


@leaf_jit
def gate_motors(pp: Array, esc: Array, t: float, dt: float, cmd: Motors) -> Motors:
    """Rotor speed commands after the ESCs: clamped to ``[0, w_max]``, zero while starting.

    Sensorless ESCs give no thrust for ``esc_startup`` seconds after the motors
    are enabled, which happens to all four together the first time any of them
    is commanded above ``PP_ESC_ARM`` (the controller's gamma_mu (47) activates
    the motors as one; a motor the mixer happens to hold at zero in that instant,
    e.g. one of the pair a yaw-rate damping switches off, starts with the others
    instead of paying the dead time again later).  ``esc`` is the per-vehicle ESC
    memory ``(5,)``: the time each motor was enabled (NaN: not yet) and how long
    all four have been commanded off; after ``esc_startup`` of all-off the ESCs
    disarm and the next start pays the dead time again (a new deployment after a
    landing).
    """
    arm = pp[X.PP_ESC_ARM]
    wmax = pp[X.PP_WMAX]
    off = cmd[0] <= arm and cmd[1] <= arm and cmd[2] <= arm and cmd[3] <= arm
    esc[4] = esc[4] + dt if off else 0.0
    if esc[4] >= pp[X.PP_ESC] and esc[4] > 0.0:
        for i in range(4):
            esc[i] = np.nan
    if not off and math.isnan(esc[0]):
        for i in range(4):
            esc[i] = t
    # four locals, not a list: a list is a heap allocation every physics step (70 ns of the
    # closed loop's step in bench_sim)
    t_on = pp[X.PP_ESC]
    g0 = min(max(cmd[0], 0.0), wmax) if not math.isnan(esc[0]) and t >= esc[0] + t_on else 0.0
    g1 = min(max(cmd[1], 0.0), wmax) if not math.isnan(esc[1]) and t >= esc[1] + t_on else 0.0
    g2 = min(max(cmd[2], 0.0), wmax) if not math.isnan(esc[2]) and t >= esc[2] + t_on else 0.0
    g3 = min(max(cmd[3], 0.0), wmax) if not math.isnan(esc[3]) and t >= esc[3] + t_on else 0.0
    return (g0, g1, g2, g3)


@parallel_jit
def _step_many(pp: Array, x: Array, cmd: Array, dt: float, n_steps: int) -> None:
    for v in numba.prange(x.shape[0]):
        c = (cmd[v, 0], cmd[v, 1], cmd[v, 2], cmd[v, 3])
        pv = pp[v]
        xv = x[v]
        for _ in range(n_steps):
            rk4_step(pv, xv, c, dt, MODE_FLIGHT)


def step_many(pp: Array, x: Array, cmd: Array, dt: float, n_steps: int = 1) -> None:
    """Advance a batch in place: ``x (N, N_X)`` under held commands ``cmd (N, 4)``.

    ``pp`` is ``(N, N_PP)`` (per-vehicle airframes); vehicles run in parallel on
    every core, each with exactly the arithmetic of :func:`rk4_step`.
    """
    _step_many(pp, x, cmd, dt, n_steps)
