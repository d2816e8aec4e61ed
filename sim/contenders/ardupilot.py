"""ArduPilot Copter's Throw mode (mode 18) as a compiled tick of the closed loop.

Read from ArduPilot's source at master ``2a929aeaf4`` (2025-10-26, as mirrored in
``fossuav/smallfastdrone``; lines below are of that commit): ``ArduCopter/mode_throw.cpp``
(MT), ``libraries/AP_Motors/AP_MotorsMulticopter.cpp`` (MM),
``libraries/AP_Motors/AP_MotorsMatrix.cpp`` (MX),
``libraries/AP_Motors/AP_Motors_Thrust_Linearization.cpp`` (TL),
``libraries/AC_AttitudeControl/AC_PosControl.cpp`` (PC), ``ArduCopter/mode.h``/``mode.cpp``.
Stages (``layout.ST_*``):

1. **waiting** (Throw_Detecting, MT 129-146): armed; motors ``SHUT_DOWN``
   (THROW_MOT_START = 0) or ``GROUND_IDLE`` (1: spinning at MOT_SPIN_ARM); zero
   throttle, the heading target follows the vehicle.  A throw (:func:`throw_detected`,
   MT 252-309): ``(free_falling || high_speed) && changing_height && no_throw_action``
   (MT 295) with ``high_speed`` |v| > 5 m/s (MT 266), ``changing_height`` v_up > 0.5
   m/s (drop: < -0.5, MT 269-274), ``free_falling`` the world-frame vertical specific
   force below 0.25 g (MT 277, NED ``accel_ef.z > -0.25 g``), ``no_throw_action`` the
   body specific force below 1 g (MT 280); the candidate's time and vertical speed are
   recorded (at most every 0.5 s, MT 299-302) and confirmed by a 2.5 m/s loss of
   vertical speed within 0.5 s (MT 305).  The wiki states speed *and* free fall:
   ``speed_gate = "documented"`` selects that reading.  THROW_ALT_MIN/MAX (MT 292)
   are 0 (off) by default and not modelled.  It needs a horizontal position
   (``HORIZ_POS_ABS``, MT 258-260): without GPS the mode cannot even be entered or
   armed (``ModeThrow::requires_GPS()`` is true, ``mode.h`` 1793; ``Copter::set_mode``
   refuses it without a position, ``mode.cpp`` 304-309), so a sweep scores such throws
   "not applicable" (:func:`sim.contenders.applicable`), not as losses.
2. **spool-up** (Throw_Wait_Throttle_Unlimited, MT 53-64, 148-153): the desired spool
   state is ``THROTTLE_UNLIMITED``; the stage ends when the motors' spool state has
   reached it (MT 61-62).  :func:`spool_step` is ``output_logic`` (MM 514-704):
   ``SHUT_DOWN`` goes to ``GROUND_IDLE`` the next tick (MM 547-549); there
   ``_spin_up_ratio`` rises by ``dt / MOT_SPOOL_TIME`` a tick to 1 (MM 582-593),
   then ``SPOOLING_UP`` raises ``_throttle_thrust_max`` until it reaches the
   throttle, which Throw mode holds at 0 in this stage (MT 141, nothing sets it in
   MT 148-153), so ``THROTTLE_UNLIMITED`` comes one tick later (MM 629-635).  From
   stop that is MOT_SPOOL_TIME (0.5 s) and three ticks; from MOT_SPIN_ARM
   (THROW_MOT_START = 1, the ratio already at ``MOT_SPIN_ARM / MOT_SPIN_MIN``, MM
   595-604) ``(1 - 0.1/0.15) * 0.5 = 0.167 s`` and two ticks.  While ``GROUND_IDLE``
   every motor gets ``_spin_up_ratio * MOT_SPIN_MIN`` (MM 458-462, MX 157-164), no
   attitude control; its thrust is :func:`idle_thrust`.  The ESCs' own start-up is
   the plant's.
3. **uprighting** (Throw_Uprighting, MT 65-67, 155-166): level roll and pitch, zero
   yaw rate (the heading target latched at detection), 50 % throttle without angle
   boost.  Done when ``rotMat.c.z > 0.866`` (tilt below 30 deg, MT 311-316).
4. **height stabilise** (Throw_HgtStabilise, MT 67-81, 168-180): the height target
   THROW_ALT_ACSND (3 m) above (drops: THROW_ALT_DCSND below) the height where
   uprighting ended; the vertical controller initialised with no descent (the
   velocity target ``max(v_up, 0)``, PC 809-823), speed limits BRAKE_MODE_SPEED_Z
   2.5 m/s and BRAKE_MODE_DECEL_RATE 7.5 m/s^2 (MT 22-28), which shape the target;
   the velocity loop's acceleration is not clamped, the throttle is (PC 1079-1104),
   so the loop here is thrust-limited.  Done when the signed height error (target
   minus height, ``AC_PosControl.h`` 367) is below 0.5 m (MT 318-322).
5. **position hold** (Throw_PosHold, MT 83-91, 182-200): hold the position where it got
   there; the mode then stays in Throw (THROW_NEXTMODE default).

Departures (stated in the shoot-out report): 200 Hz ticks, not 400 Hz (the spool
stage's tick count is the same, its length within 5 ms); the motors' thrust curve
(MOT_THST_EXPO, TL 104-153) is taken as calibrated, so in flight the commanded thrust
is the thrust; the height loop's position part is a P, not AC_PosControl's square-root
controller; the rate loops are ours (:mod:`.control`).

The 2026 setting (``setting = "2026"``) models ArduPilot pull request #32475 ("Copter:
throw mode improvements"), **still open upstream** (review "request changes",
2026-09-12), as described there and in the SmallFastDrone branch it was
flight-tested on: uprighting turns the thrust vector up the shortest way with a
yaw-*rate* target of 0 (the spin is damped, no heading is chased); uprighting ends
within 5 deg of level, or within 30 deg after 2 s, or after 3 s; height stabilise ends
when the height is good and the vertical speed is below 0.5 m/s or 2 s have passed
(drops: speed below 0.5 m/s or 3 s); drops are detected from the body-frame specific
force with a spin-aware ceiling (below ``0.5 g + 0.06 m * |w|^2``, or world-frame
vertical specific force below 0.5 g while spinning faster than 10 rad/s) and need no
horizontal position ("GPS-free drop support").  Not modelled (not precise enough in
the description): the drop confirmation time THROW_DROP_CNF and its velocity-fraction
test (drops are confirmed like upward throws, 2.5 m/s in 0.5 s), the spool-up abort,
THROW_DROP_AG, THROW_YAW_TYPE and the EKF source switching.  The plant's IMU sits at
the centre of mass, so the centripetal inflation the spin allowance corrects never
occurs here: with this plant the allowance changes nothing.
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
    rate_reset,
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
    """Throw_Detecting's test for one tick (MT 252-309); keeps the candidate's time and
    vertical speed in ``cs`` (MT 299-302) and confirms it (MT 305).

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
def idle_thrust(cp: Array, a: float) -> float:
    """Thrust of a rotor at actuator output ``a`` <= MOT_SPIN_MIN, fraction of its f_max.

    ArduPilot's thrust curve (TL 104-116, MOT_THST_EXPO) starts at MOT_SPIN_MIN ("point
    at which the thrust starts", MM MOT_SPIN_MIN's description): it gives zero thrust
    there and below.  A real rotor at its thrust onset gives a little; we take
    ``CP_IDLE_THRUST`` (1 % of full thrust) at MOT_SPIN_MIN, falling as the square of
    the output below it (rotor speed proportional to the output): 0.44 % at
    MOT_SPIN_ARM.  Close to zero, and not zero, so the plant sees the rotors turning.
    """
    smin = cp[C.CP_SPIN_MIN]
    if a <= 0.0 or smin <= 0.0:
        return 0.0
    r = min(a, smin) / smin
    return float(cp[C.CP_IDLE_THRUST] * r * r)


@jit
def spool_step(cp: Array, cs: Array, dt: float, desired: int) -> int:
    """One tick of ``AP_MotorsMulticopter::output_logic`` (MM 514-704) towards ``desired``.

    Keeps ``_spin_up_ratio`` in ``cs[CS_SPIN_UP]`` and the spool state in
    ``cs[CS_SPOOL]`` (``layout.SPOOL_*``); returns the new state.  Only the paths Throw
    mode takes: up from ``SHUT_DOWN`` or ``GROUND_IDLE`` to ``THROTTLE_UNLIMITED`` with
    the throttle at 0 (``SPOOLING_UP`` then lasts one tick, MM 629-635), the ground-idle
    ratio towards ``MOT_SPIN_ARM / MOT_SPIN_MIN`` (MM 595-604), and down to
    ``SHUT_DOWN``.  MOT_SPOOL_TIM_DN is 0 (the up time is used, MM 571, 597).
    """
    state = int(cs[C.CS_SPOOL])
    step = dt / max(cp[C.CP_SPOOL_TIME], 0.05)  # MM 516, 533-536: at least 0.05 s
    if desired == C.SPOOL_SHUT_DOWN and state != C.SPOOL_GROUND_IDLE:
        cs[C.CS_SPIN_UP] = 0.0
        cs[C.CS_SPOOL] = C.SPOOL_SHUT_DOWN
        return C.SPOOL_SHUT_DOWN
    if state == C.SPOOL_SHUT_DOWN:
        cs[C.CS_SPIN_UP] = 0.0
        if desired != C.SPOOL_SHUT_DOWN:
            cs[C.CS_SPOOL] = C.SPOOL_GROUND_IDLE  # MM 547-549: the next tick ramps
    elif state == C.SPOOL_GROUND_IDLE:
        r = cs[C.CS_SPIN_UP]
        if desired == C.SPOOL_SHUT_DOWN:
            r -= step
            if r <= 0.0:
                r = 0.0
                cs[C.CS_SPOOL] = C.SPOOL_SHUT_DOWN
        elif desired == C.SPOOL_THROTTLE_UNLIMITED:
            r += step
            if r >= 1.0:
                r = 1.0
                cs[C.CS_SPOOL] = C.SPOOL_SPOOLING_UP
        else:
            smin = cp[C.CP_SPIN_MIN]
            armed = cp[C.CP_SPIN_ARM] / smin if smin > 0.0 else 0.0
            r += min(max(armed - r, -step), step)
        cs[C.CS_SPIN_UP] = r
    elif state == C.SPOOL_SPOOLING_UP:
        # _throttle_thrust_max += step reaches min(throttle = 0, limit) at once (MM 630-635)
        cs[C.CS_SPOOL] = C.SPOOL_THROTTLE_UNLIMITED
    return int(cs[C.CS_SPOOL])


@jit
def uprighting_done(cp: Array, cs: Array, t: float, q: Quat) -> bool:
    """Throw_Uprighting's exit (classic: ``rotMat.c.z > 0.866``, MT 311-316; 2026: three tiers)."""
    cos_tilt = rotate(q, UP)[2]
    if cp[C.CP_NEWER] == 0.0:
        return cos_tilt > 0.866
    t_in = t - cs[C.CS_T_STAGE]
    return cos_tilt > 0.996 or (cos_tilt > 0.866 and t_in > 2.0) or t_in > 3.0


@jit
def height_done(cp: Array, cs: Array, t: float, z: float, vz: float) -> bool:
    """Throw_HgtStabilise's exit (classic: signed error below 0.5 m, MT 318-322; 2026: and
    slow, or a timeout)."""
    err = cs[C.CS_TARGET + 2] - z
    if cp[C.CP_NEWER] == 0.0:
        return bool(err < 0.5)
    good = abs(err) < 0.5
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
    """One tick of Throw mode: stage changes (on the spool state of the last tick, as
    ``ModeThrow::run`` precedes the motors' output), the spool logic, the stage's control.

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
        if cs[C.CS_SPOOL] == C.SPOOL_THROTTLE_UNLIMITED:  # MT 61-64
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
    if stage == C.ST_WAITING:
        desired = C.SPOOL_GROUND_IDLE if cp[C.CP_MOT_START] != 0.0 else C.SPOOL_SHUT_DOWN
    elif stage == C.ST_LANDED:
        desired = C.SPOOL_SHUT_DOWN
    else:
        desired = C.SPOOL_THROTTLE_UNLIMITED
    spool = spool_step(cp, cs, dt, desired)
    zero: Vec3 = (0.0, 0.0, 0.0)
    newer = cp[C.CP_NEWER] != 0.0
    z_t = cs[C.CS_TARGET + 2]
    if spool == C.SPOOL_SHUT_DOWN or spool == C.SPOOL_GROUND_IDLE:
        # every motor at _spin_up_ratio * MOT_SPIN_MIN, no attitude control (MX 157-164)
        rate_reset(cs, w)
        a = cs[C.CS_SPIN_UP] * cp[C.CP_SPIN_MIN] if spool == C.SPOOL_GROUND_IDLE else 0.0
        return zero, idle_thrust(cp, a) * f4, q, z, motors_on
    if stage == C.ST_WAITING or stage == C.ST_SPOOL or stage == C.ST_LANDED:
        # throttle 0 with the range open: every motor at MOT_SPIN_MIN (TL 104-108)
        rate_reset(cs, w)
        return zero, idle_thrust(cp, cp[C.CP_SPIN_MIN]) * f4, q, z, motors_on
    if stage == C.ST_UPRIGHT:
        hold = not newer
        w_sp = rate_setpoint(cp, q, UP, hold, cs[C.CS_YAW_T])
        tau = rate_torque(p, cp, cs, w_sp, w, dt)
        yaw = cs[C.CS_YAW_T] if hold else heading(q)
        return tau, cp[C.CP_UPRIGHT_THR] * f4, attitude_target(UP, yaw), z, motors_on
    # height stabilise, position hold, landing
    cs[C.CS_VZ_FF] = max(cs[C.CS_VZ_FF] - cp[C.CP_AZ_MAX] * dt, 0.0)
    if stage == C.ST_LAND:
        z_t = max(z_t - cp[C.CP_V_LAND] * dt, -1.0)
        cs[C.CS_TARGET + 2] = z_t
    a_hi = p[L.P_FMAX] / p[L.P_MASS] - g
    az = vertical_accel(cp, cs, z_t, z, vz, cs[C.CS_VZ_FF], dt, -g, a_hi)
    ax, ay = 0.0, 0.0
    if stage != C.ST_HEIGHT and cs[C.CS_XY_HOLD] != 0.0 and nav_ok:
        ax, ay = horizontal_accel(cp, cs, x, y, vx, vy, dt)
    t_d, _ = thrust_direction(cp, ax, ay, az, g)
    hold = not newer
    yaw = cs[C.CS_YAW_T] if hold else heading(q)
    w_sp = rate_setpoint(cp, q, t_d, hold, yaw)
    tau = rate_torque(p, cp, cs, w_sp, w, dt)
    F = _boosted(p, az, rotate(q, UP)[2])
    if stage == C.ST_LAND and landed(cs, z, vz, dt):
        _enter(cs, C.ST_LANDED, t)
    return tau, F, attitude_target(t_d, yaw), z_t, motors_on
