"""ArduPilot Copter's Throw mode (mode 18) as a compiled tick of the closed loop.

Written from ArduPilot's user documentation ("Throw Mode", ardupilot.org/copter/
docs/throw-mode.html), its parameter descriptions (THROW_TYPE, THROW_MOT_START,
THROW_ALT_ACSND, THROW_ALT_DCSND, MOT_SPOOL_TIME, MOT_SPIN_MIN, MOT_SPIN_ARM) and the
behaviour described in its pull requests (#3700 the mode, #4592 THROW_TYPE, #17920
the "wait for throttle unlimited" stage, #32475 the 2026 improvements); the
thresholds below are the facts those give.  Stages (``layout.ST_*``):

1. **waiting** (Throw_Detecting): armed, motors stopped (THROW_MOT_START = 0) or
   spinning at MOT_SPIN_ARM (1); the heading target follows the vehicle.
   A throw is detected (:func:`throw_detected`) from the estimated velocity:
   total speed above 5 m/s while climbing faster than 0.5 m/s (THROW_TYPE 0,
   upward) or descending faster than 0.5 m/s (1, drop), in free fall (world-frame
   specific force below 0.25 g) and released (body specific force below 1 g);
   the candidate is confirmed by a 2.5 m/s loss of vertical speed within 0.5 s
   of it (the vehicle falls).  For an upward throw that is about 0.25 s after
   the release, and the thrust arrives (spool-up, below) near the apex, as the
   documentation says ("the motors should start when the vehicle reaches the
   apex").  It needs a horizontal position: without GPS no throw is detected
   ("This mode requires GPS").  The documentation states speed *and* climb;
   ArduPilot's source accepts free fall *or* speed (so a slower throw in free
   fall is detected too): ``speed_gate = "source"`` selects that reading.
2. **spool-up** (Throw_Wait_Throttle_Unlimited): the motors ramp to MOT_SPIN_MIN
   (ground idle, MOT_SPOOL_TIME from stopped; from MOT_SPIN_ARM when THROW_MOT_START
   = 1, the rest of that ramp) and then to full range (another MOT_SPOOL_TIME),
   as ArduPilot's motor spool logic does, with no attitude control (1.0 s at
   the defaults, 0.67 s spinning slowly); the ESCs' own start-up is the plant's.
3. **uprighting** (Throw_Uprighting): level and stop rotating, 50 % throttle without
   angle boost (for the largest righting moment); the heading target is the one
   latched at detection.  Done when the tilt is below 30 deg.
4. **height stabilise** (Throw_HgtStabilise): hold THROW_ALT_ACSND (3 m) above the
   height where uprighting ended (THROW_ALT_DCSND, 1 m, below it for drops), the
   upward speed kept as the initial demand (a downward one zeroed: a hard stop),
   level; done within 0.5 m of it.
5. **position hold** (Throw_PosHold): hold the position where it got there (with
   GPS); the mode then stays in Throw (THROW_NEXTMODE default).

The 2026 setting (``setting = "2026"``, PR #32475 as described there and in the
SmallFastDrone branch it was flight-tested on): uprighting turns the thrust
vector up the shortest way with a yaw-*rate* target of 0 (the spin is damped,
no heading is chased); uprighting ends within 5 deg of level, or within 30 deg
after 2 s, or after 3 s; height stabilise ends when the height is good and the
vertical speed is below 0.5 m/s or 2 s have passed (drops: speed below 0.5 m/s
or 3 s); drops are detected from the body-frame specific force with a spin-aware
ceiling (below ``0.5 g + 0.06 m * |w|^2``, or world-frame vertical specific force
below 0.5 g while spinning faster than 10 rad/s) and need no horizontal
position.  Not modelled (not precise enough in the description): the drop
confirmation time THROW_DROP_CNF and its velocity-fraction test (drops are
confirmed like upward throws, 2.5 m/s in 0.5 s), the spool-up abort, THROW_DROP_AG,
THROW_YAW_TYPE and the EKF source switching.  The plant's IMU sits at the centre
of mass, so the centripetal inflation the spin allowance corrects never occurs
here: with this plant the allowance changes nothing.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.jit import jit
from controller.quaternion import Quat, Vec3, rotate
from sim.contenders import layout as C
from sim.contenders.control import (
    UP,
    attitude_target,
    heading,
    horizontal_accel,
    landed,
    rate_setpoint,
    rate_torque,
    thrust_direction,
    vertical_accel,
)

Array = npt.NDArray[np.float64]

CONFIRM_WINDOW = 0.5
"""[s] a candidate throw must be confirmed within this."""
CONFIRM_DROP = 2.5
"""[m/s] loss of vertical speed that confirms it."""
IMU_OFFSET_MAX = 0.06
"""[m] the 2026 drop gate's bound on the IMU's distance from the centre of mass."""


@jit
def throw_detected(cp: Array, cs: Array, t: float, acc: Vec3, w: Vec3, q: Quat, g: float,
                   v: Vec3, nav_ok: bool) -> bool:  # fmt: skip
    """Throw_Detecting's test for one tick; keeps the candidate's time and speed in ``cs``.

    ``v`` is the estimated velocity (world ENU) [m/s], ``acc``/``w`` the IMU sample,
    ``q`` the attitude estimate; ``nav_ok`` whether a horizontal position exists.
    """
    drop = cp[C.CP_THROW_TYPE] != 0.0
    newer = cp[C.CP_NEWER] != 0.0
    if not nav_ok and not (newer and drop):
        return False
    speed = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    high_speed = speed > cp[C.CP_HIGH_SPEED]
    if drop:
        changing = v[2] < -cp[C.CP_VERT_SPEED]
    else:
        changing = v[2] > cp[C.CP_VERT_SPEED]
    a_norm = math.sqrt(acc[0] ** 2 + acc[1] ** 2 + acc[2] ** 2)
    sf_up = rotate(q, acc)[2]  # world-frame vertical specific force
    if newer and drop:
        w2 = w[0] ** 2 + w[1] ** 2 + w[2] ** 2
        body = a_norm < 0.5 * g + IMU_OFFSET_MAX * w2
        spin = abs(sf_up) < 0.5 * g and math.sqrt(w2) > 10.0
        possible = body or spin
    else:
        free_falling = sf_up < 0.25 * g
        released = a_norm < g
        if cp[C.CP_SPEED_AND] != 0.0:
            possible = free_falling and high_speed and changing and released
        else:
            possible = (free_falling or high_speed) and changing and released
    if possible and t - cs[C.CS_FF_T] > CONFIRM_WINDOW:
        cs[C.CS_FF_T] = t
        cs[C.CS_FF_VZ] = v[2]
    return bool(t - cs[C.CS_FF_T] < CONFIRM_WINDOW and v[2] - cs[C.CS_FF_VZ] < -CONFIRM_DROP)


@jit
def uprighting_done(cp: Array, cs: Array, t: float, q: Quat) -> bool:
    """Throw_Uprighting's exit (classic: tilt below 30 deg; 2026: the three tiers)."""
    cos_tilt = rotate(q, UP)[2]
    if cp[C.CP_NEWER] == 0.0:
        return cos_tilt > 0.866
    t_in = t - cs[C.CS_T_STAGE]
    return cos_tilt > 0.996 or (cos_tilt > 0.866 and t_in > 2.0) or t_in > 3.0


@jit
def height_done(cp: Array, cs: Array, t: float, z: float, vz: float) -> bool:
    """Throw_HgtStabilise's exit (classic: within 0.5 m; 2026: and slow, or a timeout)."""
    good = abs(cs[C.CS_TARGET + 2] - z) < 0.5
    if cp[C.CP_NEWER] == 0.0:
        return bool(good)
    t_in = t - cs[C.CS_T_STAGE]
    slow = abs(vz) < 0.5
    if cp[C.CP_THROW_TYPE] != 0.0:
        return bool(slow or t_in > 3.0)
    return bool(good and (slow or t_in > 2.0))


@jit
def _enter(cs: Array, stage: int, t: float) -> None:
    cs[C.CS_STAGE] = stage
    cs[C.CS_T_STAGE] = t


@jit
def _boosted(p: Array, az: float, cos_tilt: float) -> float:
    """Collective [N] for a vertical acceleration: ArduPilot's angle boost (1/cos, at most
    x2) faded out past 84 deg of tilt (its inverted factor ``10 cos``)."""
    boost = 1.0 / min(max(cos_tilt, 0.5), 1.0)
    inverted = min(max(10.0 * cos_tilt, 0.0), 1.0)
    f = p[L.P_MASS] * (p[L.P_G] + az) * boost * inverted
    return float(min(max(f, 0.0), p[L.P_FMAX]))


@jit
def ardupilot_tick(p: Array, cp: Array, cs: Array, t: float, dt: float, acc: Vec3, w: Vec3,
                   q: Quat, z: float, vz: float, nav: tuple[float, float, float, float],
                   nav_ok: bool, t_land: float
                   ) -> tuple[Vec3, float, Quat, float, bool]:  # fmt: skip
    """One tick of Throw mode: stage changes, then the stage's control.

    Returns ``(torque [N m], collective [N], attitude target, height target [m],
    motors started)``; the caller mixes them (:func:`control.motor_commands`).
    """
    g = p[L.P_G]
    f4 = 4.0 * p[L.P_FMOTOR]
    x, y, vx, vy = nav
    stage = int(cs[C.CS_STAGE])
    v = (vx if nav_ok else 0.0, vy if nav_ok else 0.0, vz)
    if stage == C.ST_WAITING:
        cs[C.CS_YAW_T] = heading(q)
        if throw_detected(cp, cs, t, acc, w, q, g, v, nav_ok):
            _enter(cs, C.ST_SPOOL, t)
    elif stage == C.ST_SPOOL:
        # ground idle ramps from where it is (0, or MOT_SPIN_ARM / MOT_SPIN_MIN when spinning
        # slowly) to MOT_SPIN_MIN in MOT_SPOOL_TIME, then the throttle range opens in another
        ramp = 1.0 - (cp[C.CP_SPIN_ARM] / cp[C.CP_SPIN_MIN] if cp[C.CP_MOT_START] != 0.0 else 0.0)
        if t - cs[C.CS_T_STAGE] >= (1.0 + ramp) * cp[C.CP_SPOOL_TIME]:
            _enter(cs, C.ST_UPRIGHT, t)
    elif stage == C.ST_UPRIGHT:
        if uprighting_done(cp, cs, t, q):
            _enter(cs, C.ST_HEIGHT, t)
            up = cp[C.CP_THROW_TYPE] == 0.0
            cs[C.CS_TARGET + 2] = z + cp[C.CP_ALT_ACSND] if up else z - cp[C.CP_ALT_DCSND]
            cs[C.CS_VZ_FF] = max(vz, 0.0)
            cs[C.CS_I_VZ] = 0.0
    elif stage == C.ST_HEIGHT and height_done(cp, cs, t, z, vz):
        _enter(cs, C.ST_HOLD, t)
        cs[C.CS_TARGET] = x
        cs[C.CS_TARGET + 1] = y
        cs[C.CS_XY_HOLD] = 1.0 if nav_ok else 0.0
    stage = int(cs[C.CS_STAGE])
    if (stage == C.ST_HEIGHT or stage == C.ST_HOLD) and t >= t_land:
        _enter(cs, C.ST_LAND, t)
        stage = C.ST_LAND
    motors_on = stage >= C.ST_SPOOL and stage != C.ST_LANDED
    zero: Vec3 = (0.0, 0.0, 0.0)
    newer = cp[C.CP_NEWER] != 0.0
    z_t = cs[C.CS_TARGET + 2]
    if stage == C.ST_WAITING or stage == C.ST_LANDED:
        rate_torque(p, cp, cs, zero, w, dt, False)
        F = cp[C.CP_SPIN_ARM] * f4 if cp[C.CP_MOT_START] != 0.0 and stage == C.ST_WAITING else 0.0
        return zero, F, q, z, motors_on
    if stage == C.ST_SPOOL:
        rate_torque(p, cp, cs, zero, w, dt, False)
        return zero, cp[C.CP_SPIN_MIN] * f4, q, z, motors_on
    if stage == C.ST_UPRIGHT:
        hold = not newer
        w_sp = rate_setpoint(cp, q, UP, hold, cs[C.CS_YAW_T])
        tau = rate_torque(p, cp, cs, w_sp, w, dt, True)
        yaw = cs[C.CS_YAW_T] if hold else heading(q)
        return tau, cp[C.CP_UPRIGHT_THR] * f4, attitude_target(UP, yaw), z, motors_on
    # height stabilise, position hold, landing
    cs[C.CS_VZ_FF] = max(cs[C.CS_VZ_FF] - cp[C.CP_AZ_MAX] * dt, 0.0)
    if stage == C.ST_LAND:
        z_t = max(z_t - cp[C.CP_V_LAND] * dt, -1.0)
        cs[C.CS_TARGET + 2] = z_t
    az = vertical_accel(cp, cs, z_t, z, vz, cs[C.CS_VZ_FF], dt)
    ax, ay = 0.0, 0.0
    if stage != C.ST_HEIGHT and cs[C.CS_XY_HOLD] != 0.0 and nav_ok:
        ax, ay = horizontal_accel(cp, cs, x, y, vx, vy, dt)
    t_d, _ = thrust_direction(cp, ax, ay, az, g)
    hold = not newer
    yaw = cs[C.CS_YAW_T] if hold else heading(q)
    w_sp = rate_setpoint(cp, q, t_d, hold, yaw)
    tau = rate_torque(p, cp, cs, w_sp, w, dt, True)
    F = _boosted(p, az, rotate(q, UP)[2])
    if stage == C.ST_LAND and landed(cs, z, vz, dt):
        _enter(cs, C.ST_LANDED, t)
    return tau, F, attitude_target(t_d, yaw), z_t, motors_on
