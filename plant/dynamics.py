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

Array = npt.NDArray[np.float64]
Motors = tuple[float, float, float, float]
Work = tuple[Array, Array, Array, Array, Array]

MODE_FLIGHT = 0
MODE_MOTORS_ONLY = 1  # held by the hand or resting: only the rotors evolve


@jit
def body_wrench(pp: Array, x: Array) -> tuple[Vec3, Vec3]:
    """Rotor and drag force in body axes [N] and rotor torque [N m] at state ``x``."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    tx = 0.0
    ty = 0.0
    tz = 0.0
    kf = pp[X.PP_KF]
    ctau = pp[X.PP_CTAU]
    for i in range(4):
        w = x[X.X_M + i]
        f = kf * w * abs(w)  # f = k_f w^2 (sign kept if a rotor ever ran backwards)
        fz += f
        tx += pp[X.PP_MXY + 2 * i + 1] * f  # y_i f_i
        ty -= pp[X.PP_MXY + 2 * i] * f  # -x_i f_i
        tz -= pp[X.PP_SPIN + i] * ctau * f  # yaw reaction
    q = (x[X.X_Q], x[X.X_Q + 1], x[X.X_Q + 2], x[X.X_Q + 3])
    vb = rotate(qconj(q), (x[X.X_V], x[X.X_V + 1], x[X.X_V + 2]))
    fx -= pp[X.PP_DRAG] * vb[0]
    fy -= pp[X.PP_DRAG + 1] * vb[1]
    fz -= pp[X.PP_DRAG + 2] * vb[2]
    return (fx, fy, fz), (tx, ty, tz)


@jit
def specific_force(pp: Array, x: Array) -> Vec3:
    """What an ideal accelerometer reads in flight: ``F_b / m`` [m/s^2], body axes."""
    f, _ = body_wrench(pp, x)
    inv_m = pp[X.PP_INV_MASS]
    return (f[0] * inv_m, f[1] * inv_m, f[2] * inv_m)


@jit
def derivative(pp: Array, x: Array, cmd: Motors, mode: int, out: Array) -> None:
    """``out = x_dot`` under rotor speed commands ``cmd`` [rad/s] (already gated and clamped).

    ``mode`` :data:`MODE_MOTORS_ONLY` leaves the rigid body still (its derivative
    is 0): the hand or the ground holds it.
    """
    inv_tau = pp[X.PP_INV_TAU_M]
    for i in range(4):
        out[X.X_M + i] = (cmd[i] - x[X.X_M + i]) * inv_tau  # rotor lag
    if mode == MODE_MOTORS_ONLY:
        for i in range(X.X_M):
            out[i] = 0.0
        return
    f, tau = body_wrench(pp, x)
    inv_m = pp[X.PP_INV_MASS]
    q: Quat = (x[X.X_Q], x[X.X_Q + 1], x[X.X_Q + 2], x[X.X_Q + 3])
    fw = rotate(q, f)
    for k in range(3):
        out[X.X_P + k] = x[X.X_V + k]
        out[X.X_V + k] = fw[k] * inv_m
    out[X.X_V + 2] -= pp[X.PP_G]
    wx, wy, wz = x[X.X_W], x[X.X_W + 1], x[X.X_W + 2]
    qd = qmul(q, (0.0, wx, wy, wz))
    for k in range(4):
        out[X.X_Q + k] = 0.5 * qd[k]  # (4)
    jx, jy, jz = pp[X.PP_J], pp[X.PP_J + 1], pp[X.PP_J + 2]
    hx, hy, hz = jx * wx, jy * wy, jz * wz
    ix, iy, iz = pp[X.PP_INV_J], pp[X.PP_INV_J + 1], pp[X.PP_INV_J + 2]
    out[X.X_W] = (tau[0] - (wy * hz - wz * hy)) * ix  # (4): J W_dot = tau - W x J W
    out[X.X_W + 1] = (tau[1] - (wz * hx - wx * hz)) * iy
    out[X.X_W + 2] = (tau[2] - (wx * hy - wy * hx)) * iz


@jit
def scratch() -> Work:
    """Scratch space for :func:`rk4_step`: five ``(N_X,)`` arrays (no views: no refcounting)."""
    return (np.empty(X.N_X), np.empty(X.N_X), np.empty(X.N_X), np.empty(X.N_X), np.empty(X.N_X))


@jit
def rk4_step(pp: Array, x: Array, cmd: Motors, dt: float, mode: int, work: Work) -> None:
    """Advance ``x`` in place by ``dt`` [s] (classical RK4, commands held); renormalise ``q``.

    ``work`` is scratch space from :func:`scratch`.  In :data:`MODE_MOTORS_ONLY`
    the rigid body's derivative is zero, so only the rotor entries are
    integrated (the same arithmetic on them; the body entries would only add 0).
    """
    k1, k2, k3, k4, tmp = work
    n = X.N_X
    lo = X.X_M if mode == MODE_MOTORS_ONLY else 0  # derivative() then reads only the rotors
    derivative(pp, x, cmd, mode, k1)
    for i in range(lo, n):
        tmp[i] = x[i] + 0.5 * dt * k1[i]
    derivative(pp, tmp, cmd, mode, k2)
    for i in range(lo, n):
        tmp[i] = x[i] + 0.5 * dt * k2[i]
    derivative(pp, tmp, cmd, mode, k3)
    for i in range(lo, n):
        tmp[i] = x[i] + dt * k3[i]
    derivative(pp, tmp, cmd, mode, k4)
    h6 = dt / 6.0
    for i in range(lo, n):
        x[i] += h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    if mode == MODE_FLIGHT:
        q2 = x[X.X_Q] ** 2 + x[X.X_Q + 1] ** 2 + x[X.X_Q + 2] ** 2 + x[X.X_Q + 3] ** 2
        qn = 1.0 / math.sqrt(q2)
        for k in range(4):
            x[X.X_Q + k] *= qn


@jit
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
    out = [0.0, 0.0, 0.0, 0.0]
    for i in range(4):
        c = cmd[i]
        if not math.isnan(esc[i]) and t >= esc[i] + pp[X.PP_ESC]:
            out[i] = min(max(c, 0.0), wmax)
    return (out[0], out[1], out[2], out[3])


@parallel_jit
def _step_many(pp: Array, x: Array, cmd: Array, dt: float, n_steps: int) -> None:
    for v in numba.prange(x.shape[0]):
        work = scratch()
        c = (cmd[v, 0], cmd[v, 1], cmd[v, 2], cmd[v, 3])
        pv = pp[v]
        xv = x[v]
        for _ in range(n_steps):
            rk4_step(pv, xv, c, dt, MODE_FLIGHT, work)


def step_many(pp: Array, x: Array, cmd: Array, dt: float, n_steps: int = 1) -> None:
    """Advance a batch in place: ``x (N, N_X)`` under held commands ``cmd (N, 4)``.

    ``pp`` is ``(N, N_PP)`` (per-vehicle airframes); vehicles run in parallel on
    every core, each with exactly the arithmetic of :func:`rk4_step`.
    """
    _step_many(pp, x, cmd, dt, n_steps)
