"""The compiled closed loop: plant, sensors and the controller's own tick, one clock.

:func:`run_vehicle` simulates one throw from start to end: the physics at
``1/dt`` (RK4, :func:`plant.dynamics.rk4_step`), the IMU and altimeter at their
rates, and at every controller tick the Kalman filter and
:func:`controller.kernel.step_kernel` (the very tick open-loop replay runs),
whose rotor speed commands are held (zero-order hold) until the next tick and
pass through the ESC model.  A vehicle whose contender vector ``cp`` names a
throw-mode contender (:mod:`sim.contenders`) runs
:func:`sim.contenders.tick.contender_tick` there instead, on the same inputs
plus the fixes of a GPS receiver (in the GPS setting): the plant, the sensors
and their noise are the same for every contender.  It computes the :mod:`~sim.outcome`
inline and, when given room, records every Trace row and the plant's truth.

:func:`run_batch` runs :func:`run_vehicle` for N vehicles in parallel
(``numba.prange``), recording nothing: the same arithmetic, so a vehicle's
outcome is bit-identical alone or in any batch, whichever contender flies it.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.jit import jit, parallel_jit
from controller.kernel import new_state, params_tuple, state_tuple, write_row
from controller.kernel import tick as controller_tick
from controller.quaternion import Quat, qconj, qmul, rotate, rotation_angle
from plant import layout as X
from plant.dynamics import (
    body_wrench,
    gate_motors,
    rk4_flight,
    rk4_rotors,
)
from plant.ground import lifts_off, resting_specific_force, touchdown
from plant.hand import N_H, hand_specific_force, hand_state, pilot_reference, release_time
from plant.leaf import leaf_jit
from plant.sensors import (
    KF_Z,
    KF_ZD,
    N_KF,
    draw,
    draw_bias,
    estimate_attitude,
    kf_predict,
    kf_reset,
    kf_update,
    sample_imu,
    sonar_range,
    vertical_acceleration,
)
from sim import outcome as O
from sim.contenders import layout as C
from sim.contenders.estimator import GPS_STREAM, gps_fix
from sim.contenders.tick import contender_state, contender_tick

Array = npt.NDArray[np.float64]

# ---- recorded plant row (per controller tick) ---------------------------------
R_P = 0  # true position (3)
R_V = 3  # true velocity (3)
R_Q = 6  # true attitude (4)
R_W = 10  # true body rate (3)
R_M = 13  # rotor speeds (4)
R_PHASE = 17
R_ACC = 18  # accelerometer sample fed to the controller (3)
R_QUSR = 21  # pilot attitude (4)
R_ZUSR = 25
R_SONAR = 26  # sonar range sample [m], NaN: no echo
R_SF = 27  # true specific force (3)
N_REC = 30


@jit
def _quat(a: Array, i: int) -> Quat:
    return (a[i], a[i + 1], a[i + 2], a[i + 3])


@jit
def _init_outcome(out: Array, t_rel: float) -> None:
    for i in range(O.N_OUT):
        out[i] = np.nan
    for i in (O.O_RECOVERED, O.O_CRASHED, O.O_DIVERGED, O.O_REASON, O.O_LANDED, O.O_MAX_RATE):
        out[i] = 0.0
    out[O.O_T_RELEASE] = t_rel


@leaf_jit
def _tick_outcome(out: Array, sc: Array, row: Array, x: Array, t: float, phase: int,
                  released: bool, acc_err: Array) -> None:  # fmt: skip
    """Update the running outcome after one controller tick."""
    g_mu, g_a, g_r = row[L.C_GAMMA_MU], row[L.C_GAMMA_A], row[L.C_GAMMA_R]
    if math.isnan(out[O.O_T_LAUNCH]) and g_mu >= 0.5:
        out[O.O_T_LAUNCH] = t
    if math.isnan(out[O.O_T_HANDOVER]) and g_r >= 0.5:
        out[O.O_T_HANDOVER] = t
    if not released:
        return
    t_rel = out[O.O_T_RELEASE]
    z = x[X.X_P + 2]
    if math.isnan(out[O.O_FF_START]):
        if g_a < 0.5 and not math.isnan(out[O.O_T_LAUNCH]):
            out[O.O_FF_START] = t
    elif math.isnan(out[O.O_FF_END]) and g_a >= 0.5:
        # the last tick with gamma_a < 0.5, the end controller.events gives a free fall
        # (first to last low tick), so simulate, its report and a sweep print one interval
        out[O.O_FF_END] = t - sc[X.SC_DT] * sc[X.SC_N_CTRL]
    if out[O.O_RECOVERED] == 0.0 and g_r >= 0.5 and out[O.O_CRASHED] == 0.0:
        out[O.O_RECOVERED] = 1.0
        out[O.O_T_RECOVERY] = t - t_rel
    if t < sc[X.SC_T_LAND] and phase != X.PHASE_CRASHED:
        if math.isnan(out[O.O_MIN_HEIGHT]) or z < out[O.O_MIN_HEIGHT]:
            out[O.O_MIN_HEIGHT] = z
        if out[O.O_RECOVERED] == 0.0 or t - t_rel <= out[O.O_T_RECOVERY]:
            out[O.O_ALT_LOST] = out[O.O_Z_RELEASE] - out[O.O_MIN_HEIGHT]
    w = math.sqrt(x[X.X_W] ** 2 + x[X.X_W + 1] ** 2 + x[X.X_W + 2] ** 2)
    out[O.O_MAX_RATE] = max(out[O.O_MAX_RATE], w)
    t_settled = min(sc[X.SC_T_LAND], sc[X.SC_DURATION])
    if out[O.O_RECOVERED] != 0.0 and t_settled - sc[X.SC_SETTLE] <= t < t_settled:
        q_e = qmul(qconj(_quat(row, L.C_QD)), _quat(x, X.X_Q))
        ang = rotation_angle(q_e)
        acc_err[0] += min(ang, 2.0 * math.pi - ang)
        acc_err[1] += 1.0
    if phase == X.PHASE_GROUND and t >= sc[X.SC_T_LAND] and out[O.O_LANDED] == 0.0:
        out[O.O_LANDED] = 1.0
        out[O.O_T_LANDED] = t


@leaf_jit
def _record(rec: Array, x: Array, phase: int, acc: tuple[float, float, float], q_usr: Quat,
            z_usr: float, sonar: float, sf: tuple[float, float, float]) -> None:  # fmt: skip
    for i in range(X.X_M + 4):
        rec[i] = x[i]  # R_P..R_M mirror X_P..X_M
    rec[R_PHASE] = phase
    for k in range(3):
        rec[R_ACC + k] = acc[k]
        rec[R_SF + k] = sf[k]
    for k in range(4):
        rec[R_QUSR + k] = q_usr[k]
    rec[R_ZUSR] = z_usr
    rec[R_SONAR] = sonar


@leaf_jit
def _diverged(pp: Array, x: Array) -> int:
    for i in range(X.N_X):
        if not math.isfinite(x[i]):
            return O.REASON_NAN
    w2 = x[X.X_W] ** 2 + x[X.X_W + 1] ** 2 + x[X.X_W + 2] ** 2
    if w2 > pp[X.PP_GYRO_RANGE] ** 2:
        return O.REASON_SPIN
    if x[X.X_P] ** 2 + x[X.X_P + 1] ** 2 + x[X.X_P + 2] ** 2 > O.FLYAWAY_DISTANCE**2:
        return O.REASON_FLYAWAY
    return O.REASON_NONE


@leaf_jit
def _hold(x: Array, hs: Array) -> None:
    """Put the rigid body where the hand has it (p, v, q, Omega; rotors untouched)."""
    for k in range(3):
        x[X.X_P + k] = hs[k]
        x[X.X_V + k] = hs[3 + k]
        x[X.X_W + k] = hs[13 + k]
    for k in range(4):
        x[X.X_Q + k] = hs[9 + k]


N_OV = 12
"""Columns of a logged hand phase: acc (3), gyro (3), q (4), z, z_dot."""


@jit
def run_vehicle(p: Array, pp: Array, sc: Array, cp: Array | None, seed: np.uint64, ov: Array,
                rows: Array, rec: Array, crec: Array, out: Array) -> int:  # fmt: skip
    """Simulate one throw; return the number of controller ticks run.

    Parameters
    ----------
    p, pp, sc : controller parameters ``(N_PARAMS,)``, plant parameters
        ``(N_PP,)``, scenario ``(N_SC,)``.
    cp : contender vector ``(N_CP,)`` (:mod:`sim.contenders.layout`): which tick
        flies (``cp[CP_KIND]``; 0 the paper's controller, whose airframe values
        in ``p`` every contender uses too) and its parameters; or None: the paper's
        controller, compiled without the contenders (numba prunes the branches on
        ``cp is None`` for a None argument: a closed-loop replay of the paper's
        controller compiles none of :mod:`sim.contenders`' tick, about a third of
        the closed loop's compile time).
    seed : the vehicle's noise stream (:func:`plant.rng.vehicle_seeds`).
    ov : ``(M, N_OV)`` logged controller inputs for the ticks before the release
        (seeded from a recording, ``sc[SC_FROM_LOG] = 1``); ``(0, N_OV)`` otherwise.
    rows, rec, crec : ``(n_ticks, N_COLS)`` Trace rows, ``(n_ticks, N_REC)`` plant
        rows and ``(n_ticks, N_CREC)`` contender rows to fill, or ``(0, ...)`` to
        record nothing (sweeps).
    out : ``(N_OUT,)`` outcome, filled.
    """
    dt = sc[X.SC_DT]
    n_ctrl, n_imu, n_alt = int(sc[X.SC_N_CTRL]), int(sc[X.SC_N_IMU]), int(sc[X.SC_N_ALT])
    dt_ctrl = dt * n_ctrl
    n_steps = round(sc[X.SC_DURATION] / dt)
    # the clock in whole nanoseconds, as every log format stores it and every importer
    # reads it back ((t_ns - start) * 1e-9): replaying a written log sees these times exactly
    step_ns = round(dt * 1e9)
    record = rows.shape[0] > 0
    rowbuf = np.empty(L.N_COLS)
    crecbuf = np.empty(C.N_CREC)
    if cp is None:
        kind = C.KIND_PAPER
        gps_on = False
    else:
        kind = int(cp[C.CP_KIND])
        gps_on = kind != C.KIND_PAPER and cp[C.CP_GPS] != 0.0
    fix = np.zeros(4)
    gctr = np.full(1, GPS_STREAM, dtype=np.uint64)
    t_fix = 0.0
    s = new_state()
    st = state_tuple(s)
    pt = params_tuple(p)
    x = np.zeros(X.N_X)
    hs = np.zeros(N_H)
    esc = np.full(5, np.nan)
    esc[4] = 0.0
    kf = np.empty(N_KF)
    ctr = np.zeros(1, dtype=np.uint64)
    acc_err = np.zeros(2)
    # specific force summed over the IMU period, and the count (locals, not an array)
    sf_s0, sf_s1, sf_s2, sf_n = 0.0, 0.0, 0.0, 0.0
    # k % n_imu, k % n_alt, k % n_ctrl as counters: three integer divisions a step were
    # about 40 ns of the closed loop's step in bench_sim
    i_imu, i_alt, i_ctrl = 0, 0, 0
    zero_wr = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    wr = zero_wr
    bias = draw_bias(sc, seed, ctr)
    t_rel = release_time(sc)
    from_log = sc[X.SC_FROM_LOG] != 0.0
    _init_outcome(out, t_rel)
    phase = hand_state(sc, 0.0, hs)
    _hold(x, hs)
    if from_log:
        phase = X.PHASE_HAND
        for i in range(X.X_M):
            x[i] = sc[X.SC_REL_X + i]
    kf_reset(kf, x[X.X_P + 2], 0.0)
    cs = contender_state(x[X.X_P], x[X.X_P + 1])
    released = False
    acc = (0.0, 0.0, 0.0)
    gyro = (0.0, 0.0, 0.0)
    sf = (0.0, 0.0, 0.0)
    cmd = (0.0, 0.0, 0.0, 0.0)
    sonar = np.nan
    new_alt = False
    tick = 0
    for k in range(n_steps + 1):
        t = float(k * step_ns) * 1e-9
        if not released and t >= t_rel - 1e-9:
            released = True
            if from_log:
                for i in range(X.X_M):
                    x[i] = sc[X.SC_REL_X + i]
                kf_reset(kf, x[X.X_P + 2], x[X.X_V + 2])
            else:
                hand_state(sc, t_rel, hs)
                _hold(x, hs)
            phase = X.PHASE_FLIGHT
            out[O.O_Z_RELEASE] = x[X.X_P + 2]
        if not released:
            if not from_log:
                phase = hand_state(sc, t, hs)
                _hold(x, hs)
                sf = hand_specific_force(hs)
        elif phase == X.PHASE_FLIGHT:
            # the wrench at this state is also the RK4's first stage below (x is not
            # changed in between): computed once, bit-identical (specific_force's arithmetic)
            wr = body_wrench(pp, x)
            inv_m = pp[X.PP_INV_MASS]
            sf = (wr[0][0] * inv_m, wr[0][1] * inv_m, wr[0][2] * inv_m)
        else:
            sf = resting_specific_force(pp, x)
        q_true = _quat(x, X.X_Q)
        sf_s0 += sf[0]
        sf_s1 += sf[1]
        sf_s2 += sf[2]
        sf_n += 1.0
        if i_imu == 0:  # the IMU's anti-aliasing: the mean over its sample period
            sf_mean = (sf_s0 / sf_n, sf_s1 / sf_n, sf_s2 / sf_n)
            w_now = (x[X.X_W], x[X.X_W + 1], x[X.X_W + 2])
            acc, gyro = sample_imu(pp, sc, sf_mean, w_now, bias, seed, ctr)
            sf_s0, sf_s1, sf_s2, sf_n = 0.0, 0.0, 0.0, 0.0
        if i_alt == 0:
            r = sonar_range(pp, x[X.X_P + 2], q_true)
            if not math.isnan(r):
                r += sc[X.SC_ALT_NOISE] * draw(seed, ctr)
            sonar = r
            new_alt = True
        if i_ctrl == 0:
            row = rows[tick] if record else rowbuf
            q_est = estimate_attitude(sc, q_true, seed, ctr)
            if from_log and not released and tick < ov.shape[0]:
                a_in = (ov[tick, 0], ov[tick, 1], ov[tick, 2])
                g_in = (ov[tick, 3], ov[tick, 4], ov[tick, 5])
                q_in = (ov[tick, 6], ov[tick, 7], ov[tick, 8], ov[tick, 9])
                z_in, zd_in = ov[tick, 10], ov[tick, 11]
            else:
                if tick > 0:
                    a_z = vertical_acceleration(pp, q_est, acc)
                    kf_predict(kf, a_z, dt_ctrl, sc[X.SC_KF_ACC_SIGMA])
                if new_alt and not math.isnan(sonar):
                    cos_est = rotate(q_est, (0.0, 0.0, 1.0))[2]
                    kf_update(kf, sonar * cos_est, max(sc[X.SC_ALT_NOISE] ** 2, 1e-6))
                new_alt = False
                a_in, g_in, q_in = acc, gyro, q_est
                z_in, zd_in = kf[KF_Z], kf[KF_ZD]
            q_usr, z_usr = pilot_reference(sc, t)
            if cp is None or kind == C.KIND_PAPER:
                # step_kernel's tick on values (its state a local tuple), then its row: no
                # array in or out of the tick, so no reference counts per tick
                st, sw, ccmd = controller_tick(
                    pt, st, t, a_in, g_in, q_in, z_in, zd_in, q_usr, z_usr
                )
                write_row(row, t, g_in, q_in, z_in, zd_in, sw, ccmd)
            else:
                new_fix = gps_on and t >= t_fix - 1e-9
                if new_fix:
                    gps_fix(cp, x, seed, gctr, fix)
                    t_fix += cp[C.CP_GPS_PERIOD]
                crow = crec[tick] if record else crecbuf
                contender_tick(p, cp, cs, t, a_in, g_in, q_in, z_in, zd_in, fix, new_fix,
                               sc[X.SC_KF_ACC_SIGMA], sc[X.SC_T_LAND], row, crow)  # fmt: skip
            cmd = (row[L.C_OMEGA], row[L.C_OMEGA + 1], row[L.C_OMEGA + 2], row[L.C_OMEGA + 3])
            _tick_outcome(out, sc, row, x, t, phase, released, acc_err)
            if record:
                _record(rec[tick], x, phase, a_in, q_usr, z_usr, sonar, sf)
            out[O.O_T_END] = t
            tick += 1
        if k == n_steps:
            break
        i_imu = 0 if i_imu + 1 == n_imu else i_imu + 1  # (k + 1) % n_imu
        i_alt = 0 if i_alt + 1 == n_alt else i_alt + 1
        i_ctrl = 0 if i_ctrl + 1 == n_ctrl else i_ctrl + 1
        g = gate_motors(pp, esc, t, dt, cmd)
        if math.isnan(out[O.O_T_THRUST]) and (g[0] > 0.0 or g[1] > 0.0 or g[2] > 0.0 or g[3] > 0.0):
            out[O.O_T_THRUST] = t
        if released and phase == X.PHASE_FLIGHT:
            rk4_flight(pp, x, g, dt, wr)  # wr: computed above at this x
        elif phase == X.PHASE_FLIGHT:
            rk4_flight(pp, x, g, dt, body_wrench(pp, x))
        else:
            rk4_rotors(pp, x, g, dt)
        if phase == X.PHASE_FLIGHT:
            v_before = (x[X.X_V], x[X.X_V + 1], x[X.X_V + 2])
            ph, speed = touchdown(sc, x)
            if ph != X.PHASE_FLIGHT:
                # the ground's impulse as the accelerometer integrates it: -v / dt in one step
                imp = rotate(qconj(_quat(x, X.X_Q)), v_before)
                sf_s0 -= imp[0] / dt
                sf_s1 -= imp[1] / dt
                sf_s2 -= imp[2] / dt
                if math.isnan(out[O.O_T_CONTACT]):
                    out[O.O_T_CONTACT] = t + dt
                    out[O.O_IMPACT_SPEED] = speed
                if ph == X.PHASE_CRASHED:
                    out[O.O_CRASHED] = 1.0
                phase = ph
        elif phase == X.PHASE_GROUND and released and lifts_off(pp, x):
            phase = X.PHASE_FLIGHT
        reason = _diverged(pp, x) if i_ctrl == 0 else O.REASON_NONE  # per tick
        if reason != O.REASON_NONE:
            out[O.O_DIVERGED] = 1.0
            out[O.O_REASON] = reason
            break
        if not record and phase == X.PHASE_CRASHED:
            break
    out[O.O_N_TICKS] = tick
    out[O.O_RESETS] = st[L.S_RESETS]  # a contender leaves the state as it started
    if acc_err[1] > 0.0:
        out[O.O_SETTLED_ERR] = acc_err[0] / acc_err[1]
    return tick


@parallel_jit
def _run_batch(P: Array, PP: Array, SC: Array, CP: Array, seeds: npt.NDArray[np.uint64],
               OUT: Array) -> None:  # fmt: skip
    for v in numba.prange(P.shape[0]):
        ov = np.empty((0, N_OV))
        rows = np.empty((0, L.N_COLS))
        rec = np.empty((0, N_REC))
        crec = np.empty((0, C.N_CREC))
        run_vehicle(P[v], PP[v], SC[v], CP[v], seeds[v], ov, rows, rec, crec, OUT[v])


def run_batch(P: Array, PP: Array, SC: Array, seeds: npt.NDArray[np.uint64], OUT: Array,
              CP: Array | None = None) -> None:  # fmt: skip
    """:func:`run_vehicle` for every row, in parallel, recording nothing; fills ``OUT``.

    ``CP`` ``(N, N_CP)``: each vehicle's contender vector (default: all the paper's
    controller).  One contender per call keeps every thread on the same code path.
    """
    if CP is None:
        CP = np.zeros((P.shape[0], C.N_CP))
    _run_batch(P, PP, SC, np.ascontiguousarray(CP, dtype=np.float64), seeds, OUT)
