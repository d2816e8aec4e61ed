"""PX4's throw launch for multicopters (COM_THROW_EN) as a compiled tick of the closed loop.

Written from PX4's user guide ("Throw Launch (Multicopter)", docs.px4.io,
flight_modes_mc/throw_launch), the parameter reference (COM_THROW_EN,
COM_THROW_SPEED "minimum speed for the throw start", default 5 m/s; MPC_THR_MIN,
MPC_TILTMAX_AIR, MC_*RATE_MAX, MC_ROLL_P, MC_YAW_WEIGHT) and the discussion of the
feature's pull request (PX4-Autopilot #21170, the user-guide PR #2897, #23822):

1. **armed, waiting** (ARMED): motors locked.  When the estimated speed exceeds
   COM_THROW_SPEED the throw is detected (UNSAFE: "motors will start once falling").
2. **falling**: once the vertical velocity points down (NED ``v_z > 0``, "the vehicle
   starts falling down", i.e. past the apex) the lockdown is released (FLYING).
3. **stabilising**: the vehicle "flies according to the mode it is in", which the
   documentation tests in Position mode: with the sticks centred that brakes to
   zero velocity and then locks the altitude and, with a position estimate, the
   position where it stopped; the yaw is a rate of 0 until the spin has died
   down (below 0.5 rad/s), then its heading is locked.  Without GPS, Position
   mode falls back to Altitude mode: level attitude, height held, no horizontal
   hold (:mod:`sim.contenders.estimator`).
4. **holding** once the altitude (and, with GPS, the position) is locked.

A throw slower than COM_THROW_SPEED never releases the motors: "If this speed is
not achieved, the aircraft will fall down with the motors off."  The attitude
loop turns the thrust vector the short way (PX4's quaternion attitude control,
heading weighted by MC_YAW_WEIGHT 0.4) with the rate limits MC_ROLLRATE_MAX =
MC_PITCHRATE_MAX = 220 deg/s and MC_YAWRATE_MAX = 200 deg/s; the collective is the
size of the acceleration set-point times the mass, never below MPC_THR_MIN (12 %).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.jit import jit
from controller.quaternion import Quat, Vec3
from sim.contenders import layout as C
from sim.contenders.control import (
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

STOPPED = 0.3
"""[m/s] below this the brake counts as done and the altitude (position) is locked."""
YAW_LOCK_RATE = 0.5
"""[rad/s] the heading is locked once the yaw rate is below this."""


@jit
def px4_launch_state(cp: Array, cs: Array, t: float, v: Vec3) -> int:
    """MulticopterThrowLaunch's state change for one tick; returns the (new) stage.

    ``v`` the estimated velocity (world ENU) [m/s].
    """
    stage = int(cs[C.CS_STAGE])
    if stage == C.ST_WAITING:
        if math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2) > cp[C.CP_HIGH_SPEED]:
            cs[C.CS_STAGE] = C.ST_SPOOL
            cs[C.CS_T_STAGE] = t
    elif stage == C.ST_SPOOL and v[2] < 0.0:  # NED v_z > 0: falling
        cs[C.CS_STAGE] = C.ST_UPRIGHT
        cs[C.CS_T_STAGE] = t
        cs[C.CS_YAW_T] = np.nan
        cs[C.CS_Z_HOLD] = 0.0
        cs[C.CS_XY_HOLD] = 0.0
        cs[C.CS_I_VZ] = 0.0
    return int(cs[C.CS_STAGE])


@jit
def px4_tick(p: Array, cp: Array, cs: Array, t: float, dt: float, acc: Vec3, w: Vec3,
             q: Quat, z: float, vz: float, nav: tuple[float, float, float, float],
             nav_ok: bool, t_land: float) -> tuple[Vec3, float, Quat, float, bool]:  # fmt: skip
    """One tick of the throw launch and Position mode; the same returns as ArduPilot's tick."""
    g = p[L.P_G]
    x, y, vx, vy = nav
    v = (vx if nav_ok else 0.0, vy if nav_ok else 0.0, vz)
    stage = px4_launch_state(cp, cs, t, v)
    zero: Vec3 = (0.0, 0.0, 0.0)
    if stage == C.ST_WAITING or stage == C.ST_SPOOL or stage == C.ST_LANDED:
        rate_torque(p, cp, cs, zero, w, dt, False)
        return zero, 0.0, q, z, False
    if (stage == C.ST_UPRIGHT or stage == C.ST_HOLD) and t >= t_land:
        stage = C.ST_LAND
        cs[C.CS_STAGE] = stage
        cs[C.CS_T_STAGE] = t
        cs[C.CS_Z_HOLD] = 1.0
        cs[C.CS_TARGET + 2] = z
    # vertical: brake, then lock the altitude where it stopped
    if cs[C.CS_Z_HOLD] == 0.0 and abs(vz) < STOPPED:
        cs[C.CS_Z_HOLD] = 1.0
        cs[C.CS_TARGET + 2] = z
    if stage == C.ST_LAND:
        cs[C.CS_TARGET + 2] = max(cs[C.CS_TARGET + 2] - cp[C.CP_V_LAND] * dt, -1.0)
    z_t = cs[C.CS_TARGET + 2] if cs[C.CS_Z_HOLD] != 0.0 else z
    az = vertical_accel(cp, cs, z_t, z, vz, 0.0, dt)
    # horizontal (position mode with a position estimate): brake, then lock
    ax, ay = 0.0, 0.0
    if nav_ok:
        if cs[C.CS_XY_HOLD] == 0.0:
            cs[C.CS_TARGET] = x
            cs[C.CS_TARGET + 1] = y
            if math.sqrt(vx * vx + vy * vy) < STOPPED:
                cs[C.CS_XY_HOLD] = 1.0
        ax, ay = horizontal_accel(cp, cs, x, y, vx, vy, dt)
    if stage == C.ST_UPRIGHT and cs[C.CS_Z_HOLD] != 0.0 and (cs[C.CS_XY_HOLD] != 0.0 or not nav_ok):
        cs[C.CS_STAGE] = C.ST_HOLD
        cs[C.CS_T_STAGE] = t
    t_d, a = thrust_direction(cp, ax, ay, az, g)
    if math.isnan(cs[C.CS_YAW_T]) and abs(w[2]) < YAW_LOCK_RATE:
        cs[C.CS_YAW_T] = heading(q)
    hold = not math.isnan(cs[C.CS_YAW_T])
    yaw = cs[C.CS_YAW_T] if hold else heading(q)
    w_sp = rate_setpoint(cp, q, t_d, hold, yaw)
    tau = rate_torque(p, cp, cs, w_sp, w, dt, True)
    F = min(max(p[L.P_MASS] * a, cp[C.CP_THR_MIN] * p[L.P_FMAX]), p[L.P_FMAX])
    if stage == C.ST_LAND and landed(cs, z, vz, dt):
        cs[C.CS_STAGE] = C.ST_LANDED
        cs[C.CS_T_STAGE] = t
    return tau, F, attitude_target(t_d, yaw), z_t, True
