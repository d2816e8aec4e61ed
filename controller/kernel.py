"""One controller tick, compiled: the single implementation behind ``step`` and ``run``.

:func:`step_kernel` advances the state by one sample and writes every
intermediate signal into one Trace row; :func:`run_kernel` loops it over a
logged series; the closed-loop simulator calls :func:`step_kernel` from its own
compiled loop.  Integrals use the actual time step between ticks (right-hand
rectangle rule: the sample at ``t_k`` weighs ``t_k - t_(k-1)``; the first tick
weighs 0).

What :func:`run_kernel` stores (issue 16: the Trace of an hour at 1 kHz is 1.3 GB
of fresh memory when every column is written per tick, and the first touch of
that memory costs more than the controller): only the :data:`RUN_COLUMNS`, the
signals that depend on the controller's state, one contiguous column each.  The
inputs it copies into a Trace row (``t``, ``q``, ``gyro``, ``z``, ``z_dot``) are
the inputs themselves, and the signals that depend on one sample's inputs only
(:data:`DERIVED_COLUMNS`: the handover conditions, ``q_r``, ``q_j``, ``cos_xy``)
are computed by :func:`derive_kernel` when a reader first asks for them, through
the same :func:`stateless_part` the tick calls, so they are the same bits.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numba.np.unsafe.ndarray import to_fixed_tuple

from controller import layout as L
from controller.events import MIN_FREE_FALL
from controller.jit import jit
from controller.laws import Params, altitude_reference, attitude_torque, mix, motor_speeds, thrust
from controller.quaternion import Quat, Vec3, axis_angle, qconj, qmul, qpositive, rotation_angle
from controller.reference import blend_references, recovery_parts, user_reference
from controller.switches import (
    below_switch,
    free_fall_switch,
    launch_integrand,
    saturating_integral,
)

Array = npt.NDArray[np.float64]

RUN_COLUMNS: tuple[str, ...] = (
    "acc_norm", "gamma_a", "gamma_mu", "gamma_R",
    "q_d_w", "q_d_x", "q_d_y", "q_d_z", "err_x", "err_y", "err_z",
    "tau_x", "tau_y", "tau_z", "F", "f_1", "f_2", "f_3", "f_4",
    "omega_1", "omega_2", "omega_3", "omega_4", "z_d",
)  # fmt: skip
"""Trace columns :func:`run_kernel` writes, in its output's row order (``acc_norm`` and
``gamma_a`` depend on one sample only, but event detection reads them at once)."""
N_RUN = len(RUN_COLUMNS)

DERIVED_COLUMNS: tuple[str, ...] = (
    "gamma_theta", "gamma_Omega", "q_r_w", "q_r_x", "q_r_y", "q_r_z",
    "q_j_w", "q_j_x", "q_j_y", "q_j_z", "cos_xy",
)  # fmt: skip
"""Trace columns that depend on one sample's ``q``, ``gyro`` and ``q_usr`` only, in the
row order of :func:`derive_kernel`'s output."""
N_DERIVED = len(DERIVED_COLUMNS)


State = tuple[float, float, float, float, float, float, float, float, float, float]
"""The controller state as a value (:data:`~controller.layout.N_STATE` floats, ``S_*`` order)."""
Signals = tuple[
    float, float, float, float, float, float, Quat, Quat, Quat, Vec3, Vec3, float,
    tuple[float, float, float, float], tuple[float, float, float, float], float, float,
]  # fmt: skip
"""What one tick computes: ``(acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega, gamma_R,
q_r, q_j, q_d, err, tau, F, f, omega, z_d, cos_xy)``."""


_N_STATE = L.N_STATE  # plain globals: numba needs the lengths of to_fixed_tuple as literals
_N_PARAMS = L.N_PARAMS


@jit
def cleared(st: State) -> State:
    """``st`` with every integral and latch cleared (a new deployment, section VI); the clock
    and the reset count are kept."""
    return (
        st[L.S_STARTED], st[L.S_T_PREV], 0.0, 0.0, np.nan, np.nan, 0.0, 0.0, st[L.S_RESETS], -1.0,
    )  # fmt: skip


@jit
def reset_state(s: Array) -> None:
    """Clear every integral and latch of the state array ``s`` in place; keep the clock."""
    st = cleared(state_tuple(s))
    for k in range(L.N_STATE):
        s[k] = st[k]


@jit
def new_state() -> Array:
    """A controller state waiting on the ground (``t_0`` is its first tick)."""
    s = np.zeros(L.N_STATE)
    reset_state(s)
    return s


@jit
def state_tuple(s: Array) -> State:
    """The state array as a value."""
    return to_fixed_tuple(s, _N_STATE)  # type: ignore[call-arg, no-any-return]  # a numba intrinsic


@jit
def params_tuple(p: Array) -> tuple[float, ...]:
    """The parameter array as a value."""
    return to_fixed_tuple(p, _N_PARAMS)  # type: ignore[call-arg, no-any-return]  # a numba intrinsic


@jit
def stateless_part(
    p: Params, q: Quat, w: Vec3, q_usr: Quat
) -> tuple[float, Quat, Quat, float, float]:
    """What one tick computes from its own sample alone: ``(cos_xy, q_r, q_j, gamma_theta,
    gamma_Omega)`` by (5), (28)-(31), (38), (39)."""
    n, q_b, q_r = recovery_parts(q)  # (28)-(30)
    cos_xy = n[2]  # (5): the world z of the body z axis is the body z of the world z
    q_j = user_reference(q_usr, q)  # (31)
    theta_err = rotation_angle(q_b)  # ||2 ln(q_re)||, q_re = q_r* (x) q = q_b by (30)
    gamma_theta = below_switch(theta_err, p[L.P_ALPHA_TH], p[L.P_BETA_TH])  # (38)
    gamma_Omega = below_switch(
        math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), p[L.P_ALPHA_OM], p[L.P_BETA_OM]
    )  # (39)
    return cos_xy, q_r, q_j, gamma_theta, gamma_Omega


@jit
def tick(
    p: Params, st: State, t: float, a: Vec3, w: Vec3, q: Quat, z: float, z_dot: float,
    q_usr: Quat, z_usr: float,
) -> tuple[State, Signals]:  # fmt: skip
    """One controller tick at time ``t`` [s] from state ``st``: ``(next state, signals)``.

    Inputs: specific force ``a`` [m/s^2] and body rate ``w`` [rad/s] (body FLU),
    unit attitude ``q`` (body to world ENU), altitude ``z`` and ``z_dot`` [m, m/s]
    (NaN when not measured), pilot attitude ``q_usr`` and altitude ``z_usr`` [m].

    The one implementation of the tick, written on values: no array goes in or out, so
    the compiled loops around it pay no reference counting (issue 16: the atomic
    increments and decrements of the arrays a tick used to take were a quarter of the
    open-loop replay's time).  :func:`step_kernel` is the same tick on arrays.
    """
    started, t_prev, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets, ff_t = st
    dt = t - t_prev if started != 0.0 else 0.0

    # switches on the accelerometer: (35), (46)
    acc_norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    gamma_a = free_fall_switch(acc_norm, p[L.P_ALPHA_A], p[L.P_BETA_A])  # (35)
    i_mu += launch_integrand(acc_norm, p[L.P_ALPHA_MU], p[L.P_BETA_MU]) * dt  # (46)
    gamma_mu = saturating_integral(i_mu, p[L.P_ZETA_MU])  # (46)

    # references (28)-(31) and the handover conditions (38), (39)
    cos_xy, q_r, q_j, gamma_theta, gamma_Omega = stateless_part(p, q, w, q_usr)

    # handover: (40)
    gate = 1.0
    if p[L.P_GATED_HANDOVER] != 0.0:
        # a free fall counts once gamma_a < 0.5 has lasted MIN_FREE_FALL with the motors on
        # (first to last low tick, as the events define one): a one-sample dip at an
        # impact or a catch does not open the gate
        if gamma_mu >= 0.5 and gamma_a < 0.5:
            ff_t = 0.0 if ff_t < 0.0 else ff_t + dt
            if ff_t >= MIN_FREE_FALL - 1e-9:
                ff_seen = 1.0
        else:
            ff_t = -1.0
        gate = ff_seen
    i_r += gamma_mu * gamma_theta * gamma_Omega * gate * dt  # (40), gamma_mu gate: SPEC
    gamma_R = saturating_integral(i_r, p[L.P_BETA_R])  # (40)

    # blended reference and attitude error: (32)-(34), (37)
    short = p[L.P_SHORT_BLEND] != 0.0
    q_d = blend_references(q_r, q_j, gamma_R, short)  # (32)
    q_e = qmul(qconj(q_d), q)
    if short:
        q_e = qpositive(q_e)
    err = axis_angle(q_e)  # 2 ln(q_d* (x) q)
    tau = attitude_torque(p, gamma_a, err, w)  # (37)

    # altitude: (49)-(51), (8)
    if math.isnan(t_z0) and gamma_R >= 0.5:  # (49)
        t_z0 = t
        z_meas = p[L.P_ZMIN] if math.isnan(z) else z
        z0 = max(z_meas, max(p[L.P_ZMIN], z_usr))  # (50)
    z_d = altitude_reference(t, t_z0, z0, p[L.P_VZR], z_usr)  # (51)
    F = thrust(p, z, z_d, z_dot, cos_xy)  # (8)

    f = mix(p, tau, F)  # (42)
    omega = motor_speeds(f, gamma_mu, p[L.P_KF])  # (47)

    # reset after landing (section VI): deployed, pilot asks for the ground, vehicle on it
    landed = (
        not math.isnan(t_z0)
        and z_usr <= p[L.P_Z_LAND]
        and not math.isnan(z)
        and z <= p[L.P_Z_LAND]
        and (math.isnan(z_dot) or abs(z_dot) <= p[L.P_V_LAND])
    )
    land_t = land_t + dt if landed else 0.0
    nxt: State = (1.0, t, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets, ff_t)
    if land_t >= p[L.P_T_LAND]:
        nxt = cleared((1.0, t, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets + 1.0, ff_t))
    sig: Signals = (
        acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega, gamma_R, q_r, q_j, q_d, err, tau,
        F, f, omega, z_d, cos_xy,
    )  # fmt: skip
    return nxt, sig


@jit
def write_row(out: Array, t: float, w: Vec3, q: Quat, z: float, z_dot: float, sig: Signals) -> None:
    """One tick's full Trace row into ``out`` (``N_COLS``, ``TRACE_COLUMNS`` order)."""
    acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega, gamma_R = sig[:6]
    q_r, q_j, q_d, err, tau, F, f, omega, z_d, cos_xy = sig[6:]
    out[L.C_T] = t
    out[L.C_ACC_NORM] = acc_norm
    out[L.C_GAMMA_A] = gamma_a
    out[L.C_GAMMA_MU] = gamma_mu
    out[L.C_GAMMA_TH] = gamma_theta
    out[L.C_GAMMA_OM] = gamma_Omega
    out[L.C_GAMMA_R] = gamma_R
    for k in range(4):
        out[L.C_Q + k] = q[k]
        out[L.C_QR + k] = q_r[k]
        out[L.C_QJ + k] = q_j[k]
        out[L.C_QD + k] = q_d[k]
        out[L.C_FM + k] = f[k]
        out[L.C_OMEGA + k] = omega[k]
    for k in range(3):
        out[L.C_ERR + k] = err[k]
        out[L.C_TAU + k] = tau[k]
        out[L.C_GYRO + k] = w[k]
    out[L.C_F] = F
    out[L.C_Z] = z
    out[L.C_ZD] = z_d
    out[L.C_COS] = cos_xy
    out[L.C_ZDOT] = z_dot


@jit
def step_kernel(
    p: Array, s: Array, t: float, ax: float, ay: float, az: float, wx: float, wy: float,
    wz: float, q: Quat, z: float, z_dot: float, q_usr: Quat, z_usr: float, out: Array,
) -> None:  # fmt: skip
    """:func:`tick` on arrays: advance the state array ``s`` to time ``t`` [s] and fill the
    Trace row ``out`` (``N_COLS``); inputs as :func:`tick`'s."""
    w = (wx, wy, wz)
    nxt, sig = tick(p, state_tuple(s), t, (ax, ay, az), w, q, z, z_dot, q_usr, z_usr)
    for k in range(L.N_STATE):
        s[k] = nxt[k]
    write_row(out, t, w, q, z, z_dot, sig)


@jit
def run_kernel(
    p: Array,
    s: Array,
    t: Array,
    acc: Array,
    gyro: Array,
    q: Array,
    z: Array,
    z_dot: Array,
    q_usr: Array,
    z_usr: Array,
    out: Array,
) -> None:
    """:func:`tick` over ``N`` samples; ``out`` is ``(N_RUN, N)``: :data:`RUN_COLUMNS`,
    each into its own contiguous column."""
    pt = params_tuple(p)
    st = state_tuple(s)
    for i in range(t.shape[0]):
        st, sig = tick(
            pt,
            st,
            t[i],
            (acc[i, 0], acc[i, 1], acc[i, 2]),
            (gyro[i, 0], gyro[i, 1], gyro[i, 2]),
            (q[i, 0], q[i, 1], q[i, 2], q[i, 3]),
            z[i],
            z_dot[i],
            (q_usr[i, 0], q_usr[i, 1], q_usr[i, 2], q_usr[i, 3]),
            z_usr[i],
        )
        acc_norm, gamma_a, gamma_mu, _, _, gamma_R, _, _, q_d, err, tau, F, f, omega, z_d, _ = sig
        out[0, i] = acc_norm  # RUN_COLUMNS order
        out[1, i] = gamma_a
        out[2, i] = gamma_mu
        out[3, i] = gamma_R
        for k in range(4):
            out[4 + k, i] = q_d[k]
            out[15 + k, i] = f[k]
            out[19 + k, i] = omega[k]
        for k in range(3):
            out[8 + k, i] = err[k]
            out[11 + k, i] = tau[k]
        out[14, i] = F
        out[23, i] = z_d
    for k in range(L.N_STATE):
        s[k] = st[k]


@jit
def derive_kernel(p: Array, gyro: Array, q: Array, q_usr: Array, out: Array) -> None:
    """:data:`DERIVED_COLUMNS` of ``N`` samples into ``out`` ``(N_DERIVED, N)``, by
    :func:`stateless_part`, the very function each tick calls."""
    for i in range(q.shape[0]):
        cos_xy, q_r, q_j, g_th, g_om = stateless_part(
            p,
            (q[i, 0], q[i, 1], q[i, 2], q[i, 3]),
            (gyro[i, 0], gyro[i, 1], gyro[i, 2]),
            (q_usr[i, 0], q_usr[i, 1], q_usr[i, 2], q_usr[i, 3]),
        )
        out[0, i] = g_th
        out[1, i] = g_om
        for k in range(4):
            out[2 + k, i] = q_r[k]
            out[6 + k, i] = q_j[k]
        out[10, i] = cos_xy
