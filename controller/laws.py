"""Control laws: torque (37), thrust (8), mixer (42), motor speeds (47), altitude (49)-(51).

Units: the law works in actuator units scaled by
:class:`controller.params.ActuatorScaling` (``P_TSCALE``, ``P_FSCALE``); what
these functions return is SI (N m, N, rad/s).  ``p`` is the packed parameter
vector of :mod:`controller.layout`.
"""

from __future__ import annotations

import math

from controller import layout as L
from controller.jit import jit
from controller.quaternion import Vec3
from controller.switches import spherical_bound

Params = tuple[float, ...]
"""The packed parameters (:meth:`ControllerParams.pack`) as a value, the tuple
:func:`controller.kernel.params_tuple` makes of the array: a value pays no reference
counting, and one form compiles each law once (the array and the tuple were two)."""
Motors = tuple[float, float, float, float]


@jit
def attitude_torque(p: Params, gamma_a: float, err: Vec3, w: Vec3) -> Vec3:
    """Torque (37) [N m]: ``-Kd1 W - Gamma(gamma_a Kp err + Kd2 W) + W x J W``.

    ``err = 2 ln(q_d* (x) q)`` [rad], ``w`` the body rate [rad/s].  The two
    feedback terms are in law units and scaled to N m; the gyroscopic term
    ``W x J W`` is already physical.  (13)-(15) expand the gyroscopic term wrongly;
    this is the vector form.  With ``gamma_a = 0`` it is pure rate damping.
    """
    kp0, kp1, kp2 = p[L.P_KP], p[L.P_KP + 1], p[L.P_KP + 2]
    d20, d21, d22 = p[L.P_KD2], p[L.P_KD2 + 1], p[L.P_KD2 + 2]
    g = spherical_bound(
        (
            gamma_a * kp0 * err[0] + d20 * w[0],
            gamma_a * kp1 * err[1] + d21 * w[1],
            gamma_a * kp2 * err[2] + d22 * w[2],
        )
    )
    jx, jy, jz = p[L.P_J], p[L.P_J + 1], p[L.P_J + 2]
    hx, hy, hz = jx * w[0], jy * w[1], jz * w[2]
    gyro = (w[1] * hz - w[2] * hy, w[2] * hx - w[0] * hz, w[0] * hy - w[1] * hx)
    return (
        p[L.P_TSCALE] * (-p[L.P_KD1] * w[0] - g[0]) + gyro[0],  # (37)
        p[L.P_TSCALE + 1] * (-p[L.P_KD1 + 1] * w[1] - g[1]) + gyro[1],
        p[L.P_TSCALE + 2] * (-p[L.P_KD1 + 2] * w[2] - g[2]) + gyro[2],
    )


@jit
def thrust(p: Params, z: float, z_d: float, z_dot: float, cos_xy: float) -> float:
    """Total thrust (8) [N], clamped to ``[F_min, F_max]``.

    ``(-k_pz (z - z_d) - k_dz z_dot + m g) / cos`` in law units, scaled to N;
    ``F_min`` when ``cos <= cos_min``.  A missing (NaN) ``z`` or ``z_dot`` drops
    its term, leaving the hover feed-forward: a log without an altimeter replays
    as "hold thrust".
    """
    if cos_xy <= p[L.P_COS_MIN]:
        return float(p[L.P_FMIN])  # (8), otherwise branch
    u = p[L.P_MASS] * p[L.P_G] / p[L.P_FSCALE]
    if not math.isnan(z):
        u -= p[L.P_KPZ] * (z - z_d)
    if not math.isnan(z_dot):
        u -= p[L.P_KDZ] * z_dot
    f = p[L.P_FSCALE] * u / cos_xy  # (8)
    return float(min(max(f, p[L.P_FMIN]), p[L.P_FMAX]))


@jit
def _largest_scale(base: Motors, delta: Motors, f_max: float) -> float:
    """Largest ``s`` in [0, 1] with ``0 <= base_i + s delta_i <= f_max`` for every motor."""
    s = 1.0
    for i in range(4):
        d = delta[i]
        if d > 0.0:
            s = min(s, (f_max - base[i]) / d)
        elif d < 0.0:
            s = min(s, base[i] / -d)
    return max(s, 0.0)


@jit
def mix(p: Params, tau: Vec3, F: float) -> Motors:
    """Motor thrusts (42) [N] from torque and thrust, saturating with priority.

    ``f = A^-1 (tau, F)`` with ``A`` from the airframe geometry.  Within
    ``[0, f_max]`` per motor, total thrust comes first, then roll and pitch
    (scaled together, so their ratio is kept), then yaw with what is left: the
    torque columns of ``A^-1`` sum to zero, so scaling them never changes the
    total thrust (a naive clip would let yaw demand lift the vehicle away).
    """
    m = L.P_MIXINV  # indexed in place: a slice would be a new array, reference-counted
    f_max = p[L.P_FMOTOR]
    col_f_max = max(max(p[m + 3], p[m + 7]), max(p[m + 11], p[m + 15]))
    F = min(max(F, 0.0), f_max / col_f_max)
    base = (p[m + 3] * F, p[m + 7] * F, p[m + 11] * F, p[m + 15] * F)
    rp = (
        p[m] * tau[0] + p[m + 1] * tau[1],
        p[m + 4] * tau[0] + p[m + 5] * tau[1],
        p[m + 8] * tau[0] + p[m + 9] * tau[1],
        p[m + 12] * tau[0] + p[m + 13] * tau[1],
    )
    a = _largest_scale(base, rp, f_max)
    base = (base[0] + a * rp[0], base[1] + a * rp[1], base[2] + a * rp[2], base[3] + a * rp[3])
    return add_yaw_last((p[m + 2], p[m + 6], p[m + 10], p[m + 14]), base, tau[2], f_max)


@jit
def add_yaw_last(yaw: Motors, base: Motors, tau_z: float, f_max: float) -> Motors:
    """Motor thrusts ``base`` plus ``yaw`` (the yaw column of ``A^-1``) times ``tau_z``, scaled
    to what the motors' ``[0, f_max]`` leaves (yaw last in every saturating mixer).

    It takes the column, not the parameters, so that the paper's mixer (on the parameter
    tuple) and the contenders' (on the array) share one compiled signature."""
    yw = (yaw[0] * tau_z, yaw[1] * tau_z, yaw[2] * tau_z, yaw[3] * tau_z)
    b = _largest_scale(base, yw, f_max)
    return (
        min(max(base[0] + b * yw[0], 0.0), f_max),
        min(max(base[1] + b * yw[1], 0.0), f_max),
        min(max(base[2] + b * yw[2], 0.0), f_max),
        min(max(base[3] + b * yw[3], 0.0), f_max),
    )


@jit
def motor_speeds(f: Motors, gamma_mu: float, k_f: float) -> Motors:
    """Rotor speed commands (47) [rad/s]: ``gamma_mu sqrt(f_i / k_f)``."""
    return (
        gamma_mu * math.sqrt(f[0] / k_f),  # (47)
        gamma_mu * math.sqrt(f[1] / k_f),
        gamma_mu * math.sqrt(f[2] / k_f),
        gamma_mu * math.sqrt(f[3] / k_f),
    )


@jit
def altitude_reference(t: float, t_z0: float, z0: float, v_zr: float, z_usr: float) -> float:
    """z_d (51) [m]: ``z_usr`` before ``t_z0``, then from ``z0`` down at ``v_zr`` to ``z_usr``.

    ``t_z0`` is NaN until the vehicle is recovered (49).
    """
    if math.isnan(t_z0):
        return z_usr  # (51), otherwise branch (as printed)
    z_d = z0 - v_zr * (t - t_z0)  # (51), constant v_zr
    return max(z_d, z_usr)  # t_zf reached: hold z_usr
