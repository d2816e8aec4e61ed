"""The contenders' flight control: cascaded attitude, rate, height and position loops.

Both throw modes fly the same structure, in the style of ArduPilot's
``AC_AttitudeControl``/``AC_PosControl`` and PX4's ``mc_att_control``/``mc_rate_control``/
``mc_pos_control`` (their user documentation and parameter references):

* **attitude** (P on angle, ``CP_ANG_P``): the body z axis is turned onto the
  demanded thrust direction the short way (the thrust-vector, or "reduced
  attitude", error both projects correct first, valid from any attitude,
  inverted included); the heading is a separate, weighted term (``CP_YAW_W``)
  or absent (a yaw-rate target of 0: the spin is damped, the heading left
  where it ends).  Output: a body-rate set-point, limited per axis (``CP_RATE_MAX``).
* **rate** (PID, ``CP_RATE_P/I/D``): angular acceleration ``Kp e + Ki int e - Kd dw/dt``
  (derivative on the measurement), times the inertia: a torque.  The
  integrator is clamped (``CP_RATE_IMAX``) and held at 0 while the motors wait.
* **height** (P on position, PI on velocity): a vertical acceleration, limited;
  **position** (P on position, PI on velocity): a horizontal acceleration; the
  thrust direction is ``(a_x, a_y, g + a_z)`` with the tilt limited to ``CP_TILT_MAX``.
* the torque and the collective go through the airframe's allocation (the same
  ``A^-1`` as the paper's mixer (42)) with the priority the two projects give
  (:func:`mix_attitude_first`): roll and pitch first, the collective moved into
  what they leave, yaw last; then rotor speed commands ``sqrt(f / k_f)``.  (The
  paper's mixer keeps the thrust first: at full collective it has no torque
  left, which is not how either autopilot saturates.)

Tuning for the ``ardrone2`` airframe (inertia 2.2e-3 to 4.8e-3 kg m^2, rotor
time constant 30 ms, 200 Hz ticks), by loop shaping, inner loop first: the rate
loop sees ``Kp / (s (tau_m s + 1))`` (the torque through the rotor lag); for a
60 deg phase margin its crossover is ``tan(30 deg) / tau_m = 19 rad/s``, less the
5 ms of tick and IMU-averaging delay (-5 deg there): ``Kp = 18 /s`` roll/pitch;
then ``Ki`` lowered from ``4 Kp`` until the step check below passed (``4 Kp``
overshoots 27 %, ``2 Kp`` 17 %, ``Kp`` 12 %): ``Ki = 18 /s^2``; ``Kd = 0`` (no
phase to spare for noise at 200 Hz); yaw ``Kp = Ki = 6`` (the weak yaw
authority, ``c_tau = 3 cm``, saturates beyond that).  The angle loop sits a
factor ~4 below: ArduPilot's default ``ATC_ANG_*_P = 4.5`` and PX4's
``MC_ROLL_P = MC_PITCH_P = 6.5`` both give 2.5-3 rad/s bandwidth here and are kept.
Height and position loops keep the projects' defaults (ArduPilot ``PSC_POSZ_P 1``,
``PSC_VELZ_P 5``, ``PSC_POSXY_P 1``, ``PSC_VELXY_P 2``, ``PSC_VELXY_I 1``; PX4
``MPC_Z_P 1``, ``MPC_Z_VEL_P_ACC 4``, ``MPC_Z_VEL_I_ACC 2``, ``MPC_XY_P 0.95``,
``MPC_XY_VEL_P_ACC 1.8``, ``MPC_XY_VEL_I_ACC 0.4``), which are in SI units and
airframe-independent.  ``tests/sim/test_contenders.py`` checks the result: a
1 rad/s roll-rate step in hover settles (within 5 %) in 0.3 s with < 15 % overshoot.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.jit import jit
from controller.laws import add_yaw_last, motor_speeds
from controller.quaternion import (
    Quat,
    Vec3,
    axis_angle,
    euler_zyx,
    from_axis_angle,
    qconj,
    qmul,
    rotate,
    rotation_angle,
    shortest_arc,
)
from controller.switches import below_switch, free_fall_switch, saturating_integral
from sim.contenders import layout as C

Array = npt.NDArray[np.float64]
Motors = tuple[float, float, float, float]
UP: Vec3 = (0.0, 0.0, 1.0)


@jit
def wrap_pi(a: float) -> float:
    """``a`` wrapped to ``(-pi, pi]``."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@jit
def tilt_error(q: Quat, t_d: Vec3) -> Vec3:
    """Body-frame rotation vector [rad] turning the body z axis onto ``t_d`` the short way.

    Exactly inverted (no unique axis) it rolls: pi about the body x axis.
    """
    bz = rotate(q, UP)
    q_t = shortest_arc(bz, t_d, rotate(q, (1.0, 0.0, 0.0)))  # world frame
    return rotate(qconj(q), axis_angle(q_t))


@jit
def heading(q: Quat) -> float:
    """Heading [rad] of ``q`` once levelled the short way (defined at any attitude)."""
    q_lev = qmul(shortest_arc(rotate(q, UP), UP, rotate(q, (1.0, 0.0, 0.0))), q)
    return euler_zyx(q_lev)[2]


@jit
def attitude_target(t_d: Vec3, yaw: float) -> Quat:
    """The attitude with body z along ``t_d`` and heading ``yaw``."""
    q_yaw = from_axis_angle((0.0, 0.0, yaw))
    return qmul(shortest_arc(UP, t_d, (1.0, 0.0, 0.0)), q_yaw)


@jit
def rate_setpoint(cp: Array, q: Quat, t_d: Vec3, hold_yaw: bool, yaw_t: float) -> Vec3:
    """Body-rate set-point [rad/s] of the angle loop (see the module docstring)."""
    e = tilt_error(q, t_d)
    e_yaw = cp[C.CP_YAW_W] * wrap_pi(yaw_t - heading(q)) if hold_yaw else 0.0
    out = (
        cp[C.CP_ANG_P] * e[0],
        cp[C.CP_ANG_P + 1] * e[1],
        cp[C.CP_ANG_P + 2] * (e[2] + e_yaw),
    )
    return (
        min(max(out[0], -cp[C.CP_RATE_MAX]), cp[C.CP_RATE_MAX]),
        min(max(out[1], -cp[C.CP_RATE_MAX + 1]), cp[C.CP_RATE_MAX + 1]),
        min(max(out[2], -cp[C.CP_RATE_MAX + 2]), cp[C.CP_RATE_MAX + 2]),
    )


@jit
def rate_torque(p: Array, cp: Array, cs: Array, w_sp: Vec3, w: Vec3, dt: float) -> Vec3:
    """Torque [N m] of the rate PID; updates its integrators and the last gyro sample."""
    imax = cp[C.CP_RATE_IMAX]
    tau = [0.0, 0.0, 0.0]
    for k in range(3):
        e = w_sp[k] - w[k]
        if dt > 0.0:
            i = cs[C.CS_I_RATE + k] + cp[C.CP_RATE_I + k] * e * dt
            cs[C.CS_I_RATE + k] = min(max(i, -imax), imax)
        d = -(w[k] - cs[C.CS_W_PREV + k]) / dt if dt > 0.0 else 0.0
        cs[C.CS_W_PREV + k] = w[k]
        alpha = cp[C.CP_RATE_P + k] * e + cs[C.CS_I_RATE + k] + cp[C.CP_RATE_D + k] * d
        tau[k] = p[L.P_J + k] * alpha
    return (tau[0], tau[1], tau[2])


@jit
def rate_reset(cs: Array, w: Vec3) -> None:
    """The rate PID idle (no attitude control): integrators cleared, the gyro sample kept for
    the next derivative.  A function of its own, not a flag of :func:`rate_torque`: a literal
    ``True``/``False`` argument compiled that one twice (one signature per literal)."""
    for k in range(3):
        cs[C.CS_I_RATE + k] = 0.0
        cs[C.CS_W_PREV + k] = w[k]


@jit
def vertical_accel(cp: Array, cs: Array, z_t: float, z: float, vz: float, vz_ff: float,
                   dt: float, a_lo: float, a_hi: float) -> float:  # fmt: skip
    """Vertical acceleration set-point [m/s^2] of the height loop (P position, PI speed).

    ``a_lo``, ``a_hi``: the accelerations the collective's limits allow [m/s^2].  With
    ``CP_AZ_CLAMP`` the output is also clamped to ``CP_AZ_MAX``; without it the loop is
    limited by the thrust alone, as both firmwares' velocity loops are (ArduPilot
    ``AC_PosControl::update_U_controller``, PX4 ``PositionControl::_velocityControl``,
    cited in :mod:`.ardupilot` and :mod:`.px4`).  The integrator is clamped to
    ``CP_VZ_IMAX`` and frozen while the output sits on a thrust limit and the error
    pushes further (PX4's vertical anti-windup; ArduPilot's motor-limit flags).
    """
    vz_sp = min(max(cp[C.CP_Z_P] * (z_t - z) + vz_ff, -cp[C.CP_VZ_DN]), cp[C.CP_VZ_UP])
    e = vz_sp - vz
    lo, hi = a_lo, a_hi
    if cp[C.CP_AZ_CLAMP] != 0.0:
        lo, hi = max(lo, -cp[C.CP_AZ_MAX]), min(hi, cp[C.CP_AZ_MAX])
    raw = cp[C.CP_VZ_P] * e + cs[C.CS_I_VZ]
    if not ((raw >= hi and e > 0.0) or (raw <= lo and e < 0.0)):
        imax = cp[C.CP_VZ_IMAX]
        cs[C.CS_I_VZ] = min(max(cs[C.CS_I_VZ] + cp[C.CP_VZ_I] * e * dt, -imax), imax)
    return float(min(max(cp[C.CP_VZ_P] * e + cs[C.CS_I_VZ], lo), hi))


@jit
def horizontal_accel(cp: Array, cs: Array, x: float, y: float, vx: float, vy: float,
                     dt: float) -> tuple[float, float]:  # fmt: skip
    """Horizontal acceleration set-point [m/s^2] holding ``CS_TARGET`` (P position, PI speed)."""
    sx = cp[C.CP_XY_P] * (cs[C.CS_TARGET] - x)
    sy = cp[C.CP_XY_P] * (cs[C.CS_TARGET + 1] - y)
    n = math.sqrt(sx * sx + sy * sy)
    if n > cp[C.CP_VXY_MAX]:
        sx, sy = sx * cp[C.CP_VXY_MAX] / n, sy * cp[C.CP_VXY_MAX] / n
    ex, ey = sx - vx, sy - vy
    cs[C.CS_I_VXY] += cp[C.CP_VXY_I] * ex * dt
    cs[C.CS_I_VXY + 1] += cp[C.CP_VXY_I] * ey * dt
    return (cp[C.CP_VXY_P] * ex + cs[C.CS_I_VXY], cp[C.CP_VXY_P] * ey + cs[C.CS_I_VXY + 1])


@jit
def thrust_direction(cp: Array, ax: float, ay: float, az: float, g: float) -> tuple[Vec3, float]:
    """Unit thrust direction of the acceleration set-point, tilt limited, and its size [m/s^2]."""
    vz = max(g + az, 0.1 * g)
    h = math.sqrt(ax * ax + ay * ay)
    h_max = vz * math.tan(cp[C.CP_TILT_MAX])
    if h > h_max:
        ax, ay = ax * h_max / h, ay * h_max / h
    n = math.sqrt(ax * ax + ay * ay + vz * vz)
    return (ax / n, ay / n, vz / n), n


@jit
def mix_attitude_first(p: Array, tau: Vec3, F: float) -> Motors:
    """Motor thrusts [N] for torque ``tau`` and collective ``F``, attitude before thrust.

    ``f = A^-1 (tau, F)`` per motor, within ``[0, f_max]``: the roll/pitch part is
    kept whole if its spread fits a motor's range (else scaled down, direction
    kept), the collective is moved into the range that leaves (ArduPilot's
    ``AP_MotorsMatrix`` and PX4's control allocation both lower, or raise, the
    throttle to keep roll and pitch), and the yaw part gets what is left.
    """
    m = p[L.P_MIXINV : L.P_MIXINV + 16]
    f_max = p[L.P_FMOTOR]
    rp = [m[4 * i] * tau[0] + m[4 * i + 1] * tau[1] for i in range(4)]
    c = [m[4 * i + 3] for i in range(4)]
    spread = max(rp) - min(rp)
    if spread > f_max:
        k = f_max / spread
        rp = [r * k for r in rp]
    lo = 0.0
    hi = math.inf
    for i in range(4):
        lo = max(lo, -rp[i] / c[i])
        hi = min(hi, (f_max - rp[i]) / c[i])
    F = min(max(F, lo), max(hi, lo))
    base = (c[0] * F + rp[0], c[1] * F + rp[1], c[2] * F + rp[2], c[3] * F + rp[3])
    return add_yaw_last((m[2], m[6], m[10], m[14]), base, tau[2], f_max)


@jit
def motor_commands(p: Array, tau: Vec3, F: float) -> tuple[Motors, Motors]:
    """Motor thrusts [N] (:func:`mix_attitude_first`) and rotor speed commands [rad/s]."""
    f = mix_attitude_first(p, tau, F)
    return f, motor_speeds(f, 1.0, p[L.P_KF])


@jit
def fill_row(p: Array, cs: Array, row: Array, t: float, dt: float, acc: Vec3, w: Vec3, q: Quat,
             z: float, z_dot: float, q_d: Quat, z_d: float, tau: Vec3, F: float, f: Motors,
             omega: Motors, motors_on: bool) -> None:  # fmt: skip
    """Fill a Trace row for a contender; the recovery verdict is the paper's own test.

    ``gamma_a`` is (35) on the accelerometer (what the outcome dates the free fall
    by), ``gamma_mu`` is 1 once the contender has started its motors (a launch
    detected), and ``gamma_R`` the handover integral (38)-(40) with the paper's
    thresholds (tilt below pi/4, rate below pi/4 rad/s, sustained) on this
    contender's own inputs, gated by its motors: "recovered" and the time to
    recovery mean the same thing in every column of a shoot-out.
    """
    acc_norm = math.sqrt(acc[0] ** 2 + acc[1] ** 2 + acc[2] ** 2)
    g_a = free_fall_switch(acc_norm, p[L.P_ALPHA_A], p[L.P_BETA_A])
    g_mu = 1.0 if motors_on else 0.0
    cos_xy = rotate(q, UP)[2]
    tilt = math.acos(min(max(cos_xy, -1.0), 1.0))
    g_th = below_switch(tilt, p[L.P_ALPHA_TH], p[L.P_BETA_TH])
    g_om = below_switch(math.sqrt(w[0] ** 2 + w[1] ** 2 + w[2] ** 2), p[L.P_ALPHA_OM],
                        p[L.P_BETA_OM])  # fmt: skip
    cs[C.CS_I_R] += g_mu * g_th * g_om * dt
    g_r = saturating_integral(cs[C.CS_I_R], p[L.P_BETA_R])
    q_r = attitude_target(UP, heading(q))
    q_e = qmul(qconj(q_d), q)
    if rotation_angle(q_e) > math.pi:  # the short way
        q_e = (-q_e[0], -q_e[1], -q_e[2], -q_e[3])
    err = axis_angle(q_e)
    row[L.C_T] = t
    row[L.C_ACC_NORM] = acc_norm
    row[L.C_GAMMA_A] = g_a
    row[L.C_GAMMA_MU] = g_mu
    row[L.C_GAMMA_TH] = g_th
    row[L.C_GAMMA_OM] = g_om
    row[L.C_GAMMA_R] = g_r
    for k in range(4):
        row[L.C_Q + k] = q[k]
        row[L.C_QR + k] = q_r[k]
        row[L.C_QJ + k] = q_d[k]
        row[L.C_QD + k] = q_d[k]
        row[L.C_FM + k] = f[k]
        row[L.C_OMEGA + k] = omega[k]
    for k in range(3):
        row[L.C_ERR + k] = err[k]
        row[L.C_TAU + k] = tau[k]
        row[L.C_GYRO + k] = w[k]
    row[L.C_F] = F
    row[L.C_Z] = z
    row[L.C_ZD] = z_d
    row[L.C_COS] = cos_xy
    row[L.C_ZDOT] = z_dot


@jit
def landed(cs: Array, z: float, vz: float, dt: float) -> bool:
    """Land detector: estimated height below 0.1 m, slower than 0.3 m/s, for 0.5 s."""
    on = z < 0.1 and abs(vz) < 0.3
    cs[C.CS_LAND_T] = cs[C.CS_LAND_T] + dt if on else 0.0
    return bool(cs[C.CS_LAND_T] >= 0.5)
