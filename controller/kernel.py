"""One controller tick, compiled: the single implementation behind ``step`` and ``run``.

:func:`step_kernel` advances the state by one sample and writes every
intermediate signal into one Trace row; :func:`run_kernel` loops it over a
logged series; the closed-loop simulator calls :func:`step_kernel` from its own
compiled loop.  Integrals use the actual time step between ticks (right-hand
rectangle rule: the sample at ``t_k`` weighs ``t_k - t_(k-1)``; the first tick
weighs 0).

The tick is two functions: :func:`advance` (the switches, the integrals and latches
of the state, the altitude reference) and :func:`command` (what follows from them
and the sample: the blended reference, the attitude error, torque, thrust, mixer and
rotor speeds).  :func:`tick` is the two in order; :func:`step_kernel` is it on arrays.

What :func:`run_kernel` stores (issue 16: the Trace of an hour at 1 kHz is 1.3 GB
of fresh memory when every column is written per tick, and the first touch of
that memory costs more than the controller): only :func:`advance`, and only the
:data:`RUN_COLUMNS`, the three signals that depend on the controller's state, one
contiguous column each.  The inputs a Trace row copies (``t``, ``q``, ``gyro``,
``z``, ``z_dot``) are the inputs themselves, and every other signal depends on one
sample's inputs and those three only: :func:`derive_kernel` computes them (in the
groups of :data:`DERIVED_GROUPS`) when a reader first asks for one, through the very
:func:`stateless_part` and :func:`command` the tick calls, so they are the same bits.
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

RUN_COLUMNS: tuple[str, ...] = ("gamma_mu", "gamma_R", "z_d")
"""Trace columns :func:`run_kernel` writes, in its output's row order: those that depend on
the controller's state (the integrals of (46) and (40), the latch of (49))."""
N_RUN = len(RUN_COLUMNS)

SWITCH_COLUMNS: tuple[str, ...] = ("acc_norm", "gamma_a")
STATELESS_COLUMNS: tuple[str, ...] = (
    "gamma_theta", "gamma_Omega", "q_r_w", "q_r_x", "q_r_y", "q_r_z",
    "q_j_w", "q_j_x", "q_j_y", "q_j_z", "cos_xy",
)  # fmt: skip
COMMAND_COLUMNS: tuple[str, ...] = (
    "q_d_w", "q_d_x", "q_d_y", "q_d_z", "err_x", "err_y", "err_z",
    "tau_x", "tau_y", "tau_z", "F", "f_1", "f_2", "f_3", "f_4",
    "omega_1", "omega_2", "omega_3", "omega_4",
)  # fmt: skip
DERIVED_GROUPS: tuple[tuple[str, ...], ...] = (SWITCH_COLUMNS, STATELESS_COLUMNS + COMMAND_COLUMNS)
"""Trace columns computed on first read, by group (:func:`derive_kernel`'s ``group``): the
accelerometer's switch (35) and norm (what event detection reads first); then what (5),
(28)-(31), (38), (39) make of one sample's attitude and rate together with
:func:`command`'s outputs, which need them (one pass: a report reads them all)."""
DERIVED_COLUMNS: tuple[str, ...] = SWITCH_COLUMNS + STATELESS_COLUMNS + COMMAND_COLUMNS
N_DERIVED = len(DERIVED_COLUMNS)


State = tuple[float, float, float, float, float, float, float, float, float, float, float]
"""The controller state as a value (:data:`~controller.layout.N_STATE` floats, ``S_*`` order)."""
Motors = tuple[float, float, float, float]
Switches = tuple[float, float, float, float, float, float, Quat, Quat, float, float]
"""What :func:`advance` computes: ``(acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega,
gamma_R, q_r, q_j, z_d, cos_xy)``."""
Command = tuple[Quat, Vec3, Vec3, float, Motors, Motors]
"""What :func:`command` computes: ``(q_d, err, tau, F, f, omega)``."""


GATE_ACC = 0.8 * 9.81
"""[m/s^2] The handover gate's "under the rotors' minimum thrust" level of the specific force
(the gated variants, :data:`controller.params.VARIANTS`).

Held in a hand (still, knocked, carried) the accelerometer reads about g, and a knock only
adds to it; flying free it reads what the rotors push: nothing in the ESC start-up's free
fall, and about ``F_min / m`` (0.6 g by default) while (8) holds the minimum thrust above
``z_usr`` before the handover.  Under that thrust a thrown vehicle reads 0.45-0.7 g, so
gamma_a (35) flickers about 0.5 and a contiguous free fall of MIN_FREE_FALL may never come
(fast ESCs, motors idling from the hand: issue 20).  The gate therefore counts, with the
motors on (gamma_mu >= 0.5), the net time the vehicle has been seen free of the hand: a
free-fall tick (gamma_a < 0.5) adds its dt, a tick below GATE_ACC adds GATE_WEIGHT of it, a
supported tick takes GATE_WEIGHT of it away (never below 0), and the gate opens at
MIN_FREE_FALL: after 0.1 s of free fall as before, or after 0.3 s under the minimum thrust.
A hand's lowering (below 0.8 g, then above g as it stops) does not add up: the AR.Drone
recording, carried by hand after the knock that latches gamma_mu at 8.56 s, peaks at 0.073
(0.22 s at 0.58-0.8 g) before its real drop at 21.4 s opens the gate at 21.48 s
(``sample_logs/sweeps/gate_decision.py`` prints the decision)."""

GATE_WEIGHT = 1.0 / 3.0
"""What a tick below GATE_ACC (but not in free fall) adds to the handover gate's count, and
a supported tick takes away, per second (see GATE_ACC)."""

_N_STATE = L.N_STATE  # plain globals: numba needs the lengths of to_fixed_tuple as literals
_N_PARAMS = L.N_PARAMS


@jit
def cleared(st: State) -> State:
    """``st`` with every integral and latch cleared (a new deployment, section VI); the clock,
    the reset count and the re-arm timer of (46) are kept."""
    return (
        st[L.S_STARTED], st[L.S_T_PREV], 0.0, 0.0, np.nan, np.nan, 0.0, 0.0, st[L.S_RESETS], -1.0,
        st[L.S_REARM],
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
    s[L.S_REARM] = -1.0  # armed: t_0 of (46) is the first tick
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
def advance(
    p: Params, st: State, t: float, a: Vec3, w: Vec3, q: Quat, z: float, z_dot: float,
    q_usr: Quat, z_usr: float,
) -> tuple[State, Switches]:  # fmt: skip
    """The state part of one tick at time ``t`` [s] from state ``st``: ``(next state,
    switches)``, by (35), (38)-(40), (46), (49)-(51) and the landing reset.

    Inputs: specific force ``a`` [m/s^2] and body rate ``w`` [rad/s] (body FLU),
    unit attitude ``q`` (body to world ENU), altitude ``z`` and ``z_dot`` [m, m/s]
    (NaN when not measured), pilot attitude ``q_usr`` and altitude ``z_usr`` [m].

    Written on values: no array goes in or out, so the compiled loops around it pay
    no reference counting (issue 16: the atomic increments and decrements of the arrays
    a tick used to take were a quarter of the open-loop replay's time).
    """
    started, t_prev, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets, ff_t, rearm = st
    dt = t - t_prev if started != 0.0 else 0.0

    # switches on the accelerometer: (35), (46)
    acc_norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    gamma_a = free_fall_switch(acc_norm, p[L.P_ALPHA_A], p[L.P_BETA_A])  # (35)
    if rearm >= 0.0:
        # after a landing reset, (46)'s t_0 ("when the quadrotor starts waiting to be
        # launched") is when the vehicle has rested t_land below the launch threshold: the
        # touchdown's own spikes are not integrated, so the motors stay off on the ground
        rearm = rearm + dt if acc_norm < p[L.P_ALPHA_MU] else 0.0
        if rearm >= p[L.P_T_LAND]:
            rearm = -1.0
    else:
        i_mu += launch_integrand(acc_norm, p[L.P_ALPHA_MU], p[L.P_BETA_MU]) * dt  # (46)
    gamma_mu = saturating_integral(i_mu, p[L.P_ZETA_MU])  # (46)

    # references (28)-(31) and the handover conditions (38), (39)
    cos_xy, q_r, q_j, gamma_theta, gamma_Omega = stateless_part(p, q, w, q_usr)

    # handover: (40)
    gate = 1.0
    if p[L.P_GATED_HANDOVER] != 0.0:
        # the gate opens once the vehicle has been seen flying free of the hand, with the
        # motors on: a net MIN_FREE_FALL of free fall, where a tick under the rotors'
        # minimum thrust counts a third and a supported tick takes a third away (never
        # below 0), see GATE_ACC
        if gamma_mu >= 0.5:
            if gamma_a < 0.5:
                ff_t = max(ff_t, 0.0) + dt
            elif acc_norm < GATE_ACC:
                ff_t = max(ff_t, 0.0) + GATE_WEIGHT * dt
            else:
                ff_t = max(ff_t - GATE_WEIGHT * dt, 0.0)
            if ff_t >= MIN_FREE_FALL - 1e-9:
                ff_seen = 1.0
        else:
            ff_t = -1.0
        gate = ff_seen
    i_r += gamma_mu * gamma_theta * gamma_Omega * gate * dt  # (40), gamma_mu gate: SPEC
    gamma_R = saturating_integral(i_r, p[L.P_BETA_R])  # (40)

    # altitude: (49)-(51)
    if math.isnan(t_z0) and gamma_R >= 0.5:  # (49)
        t_z0 = t
        z_meas = p[L.P_ZMIN] if math.isnan(z) else z
        z0 = max(z_meas, max(p[L.P_ZMIN], z_usr))  # (50)
    z_d = altitude_reference(t, t_z0, z0, p[L.P_VZR], z_usr)  # (51)

    # reset after landing (section VI): deployed, pilot asks for the ground, vehicle on it
    landed = (
        not math.isnan(t_z0)
        and z_usr <= p[L.P_Z_LAND]
        and not math.isnan(z)
        and z <= p[L.P_Z_LAND]
        and (math.isnan(z_dot) or abs(z_dot) <= p[L.P_V_LAND])
    )
    land_t = land_t + dt if landed else 0.0
    nxt: State = (1.0, t, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets, ff_t, rearm)
    if land_t >= p[L.P_T_LAND]:  # the reset; (46) waits to be re-armed (rearm = 0)
        nxt = cleared((1.0, t, i_mu, i_r, t_z0, z0, ff_seen, land_t, resets + 1.0, ff_t, 0.0))
    sw: Switches = (
        acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega, gamma_R, q_r, q_j, z_d, cos_xy,
    )  # fmt: skip
    return nxt, sw


@jit
def command(
    p: Params, gamma_a: float, gamma_mu: float, gamma_R: float, q_r: Quat, q_j: Quat,
    z_d: float, cos_xy: float, w: Vec3, q: Quat, z: float, z_dot: float,
) -> Command:  # fmt: skip
    """What one tick commands from its switches and sample: ``(q_d, err, tau, F, f, omega)``
    by (32)-(34), (37), (8), (42), (47)."""
    short = p[L.P_SHORT_BLEND] != 0.0
    q_d = blend_references(q_r, q_j, gamma_R, short)  # (32)
    q_e = qmul(qconj(q_d), q)
    if short:
        q_e = qpositive(q_e)
    err = axis_angle(q_e)  # 2 ln(q_d* (x) q)
    tau = attitude_torque(p, gamma_a, err, w)  # (37)
    F = thrust(p, z, z_d, z_dot, cos_xy)  # (8)
    f = mix(p, tau, F)  # (42)
    omega = motor_speeds(f, gamma_mu, p[L.P_KF])  # (47)
    return q_d, err, tau, F, f, omega


@jit
def tick(
    p: Params, st: State, t: float, a: Vec3, w: Vec3, q: Quat, z: float, z_dot: float,
    q_usr: Quat, z_usr: float,
) -> tuple[State, Switches, Command]:  # fmt: skip
    """One controller tick (inputs as :func:`advance`'s): ``(next state, switches, command)``."""
    nxt, sw = advance(p, st, t, a, w, q, z, z_dot, q_usr, z_usr)
    _, gamma_a, gamma_mu, _, _, gamma_R, q_r, q_j, z_d, cos_xy = sw
    cmd = command(p, gamma_a, gamma_mu, gamma_R, q_r, q_j, z_d, cos_xy, w, q, z, z_dot)
    return nxt, sw, cmd


@jit
def write_row(
    out: Array, t: float, w: Vec3, q: Quat, z: float, z_dot: float, sw: Switches, cmd: Command
) -> None:
    """One tick's full Trace row into ``out`` (``N_COLS``, ``TRACE_COLUMNS`` order)."""
    acc_norm, gamma_a, gamma_mu, gamma_theta, gamma_Omega, gamma_R, q_r, q_j, z_d, cos_xy = sw
    q_d, err, tau, F, f, omega = cmd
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
    Trace row ``out`` (``N_COLS``); inputs as :func:`advance`'s."""
    w = (wx, wy, wz)
    pt = params_tuple(p)
    nxt, sw, cmd = tick(pt, state_tuple(s), t, (ax, ay, az), w, q, z, z_dot, q_usr, z_usr)
    for k in range(L.N_STATE):
        s[k] = nxt[k]
    write_row(out, t, w, q, z, z_dot, sw, cmd)


@jit
def row_of(rows: int, i: int) -> int:
    """Row ``i`` of a series of ``rows`` rows, or row 0 of a one-row series (a constant
    input, as :class:`~controller.core.ControllerInputs` keeps its defaults: one row, not N).
    Called with the length, not the array: one compiled signature for 1-D and 2-D inputs."""
    return i if rows > 1 else 0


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
    """:func:`advance` over ``N`` samples from state ``s`` (updated); ``out`` is
    ``(N_RUN, N)``: :data:`RUN_COLUMNS`, each into its own contiguous column."""
    pt = params_tuple(p)
    st = state_tuple(s)
    for i in range(t.shape[0]):
        iz, iu = row_of(z.shape[0], i), row_of(q_usr.shape[0], i)
        st, sw = advance(
            pt,
            st,
            t[i],
            (acc[i, 0], acc[i, 1], acc[i, 2]),
            (gyro[i, 0], gyro[i, 1], gyro[i, 2]),
            (q[i, 0], q[i, 1], q[i, 2], q[i, 3]),
            z[iz],
            z_dot[row_of(z_dot.shape[0], i)],
            (q_usr[iu, 0], q_usr[iu, 1], q_usr[iu, 2], q_usr[iu, 3]),
            z_usr[row_of(z_usr.shape[0], i)],
        )
        out[0, i] = sw[2]  # gamma_mu
        out[1, i] = sw[5]  # gamma_R
        out[2, i] = sw[8]  # z_d
    for k in range(L.N_STATE):
        s[k] = st[k]


@jit
def derive_kernel(
    group: int, p: Array, acc: Array, gyro: Array, q: Array, z: Array, z_dot: Array,
    q_usr: Array, run: Array, out: Array,
) -> None:  # fmt: skip
    """The columns of :data:`DERIVED_GROUPS` ``[group]`` of ``N`` samples into ``out``
    ``(len(group), N)``, from the inputs and ``run`` (:func:`run_kernel`'s ``(N_RUN, N)``),
    by the very functions each tick calls."""
    pt = params_tuple(p)
    for i in range(q.shape[0]):
        a = (acc[i, 0], acc[i, 1], acc[i, 2])
        acc_norm = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
        gamma_a = free_fall_switch(acc_norm, pt[L.P_ALPHA_A], pt[L.P_BETA_A])  # (35)
        if group == 0:
            out[0, i] = acc_norm
            out[1, i] = gamma_a
            continue
        qi = (q[i, 0], q[i, 1], q[i, 2], q[i, 3])
        w = (gyro[i, 0], gyro[i, 1], gyro[i, 2])
        iu = row_of(q_usr.shape[0], i)
        q_usr_i = (q_usr[iu, 0], q_usr[iu, 1], q_usr[iu, 2], q_usr[iu, 3])
        cos_xy, q_r, q_j, g_th, g_om = stateless_part(pt, qi, w, q_usr_i)
        for k in range(4):
            out[2 + k, i] = q_r[k]
            out[6 + k, i] = q_j[k]
        out[0, i] = g_th
        out[1, i] = g_om
        out[10, i] = cos_xy
        gamma_mu, gamma_R, z_d = run[0, i], run[1, i], run[2, i]
        q_d, err, tau, F, f, omega = command(
            pt, gamma_a, gamma_mu, gamma_R, q_r, q_j, z_d, cos_xy, w, qi,
            z[row_of(z.shape[0], i)], z_dot[row_of(z_dot.shape[0], i)],
        )  # fmt: skip
        for k in range(4):
            out[11 + k, i] = q_d[k]
            out[22 + k, i] = f[k]
            out[26 + k, i] = omega[k]
        for k in range(3):
            out[15 + k, i] = err[k]
            out[18 + k, i] = tau[k]
        out[21, i] = F
