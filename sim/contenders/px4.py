"""PX4's throw launch for multicopters (COM_THROW_EN) as a compiled tick of the closed loop.

Read from PX4-Autopilot's source at ``44013e351c`` (main, 2025-05-22, as mirrored in
``DrinkingHook/PX4-Autopilot``; lines below are of that commit):
``src/modules/commander/MulticopterThrowLaunch/MulticopterThrowLaunch.cpp`` (TL),
``src/modules/mc_pos_control/PositionControl/PositionControl.cpp`` (PC),
``src/modules/mc_pos_control/MulticopterPositionControl.cpp`` (MPC),
``src/modules/mc_pos_control/Takeoff/Takeoff.cpp`` (TO),
``src/modules/flight_mode_manager/tasks/ManualAltitude/FlightTaskManualAltitude.cpp``
(MA), ``src/modules/commander/ModeUtil/mode_requirements.cpp`` (MR); and the user
guide ("Throw Launch (Multicopter)").

1. **armed, waiting** (ARMED, TL 66-72): motors locked (actuator lockdown).  When the
   estimated velocity is longer than COM_THROW_SPEED (5 m/s, whatever its direction)
   the throw is detected (UNSAFE: "motors will start once falling").
2. **falling** (UNSAFE, TL 74-80): once the vertical velocity points down (NED
   ``v_z > 0``) the lockdown is released (FLYING).  A throw slower than
   COM_THROW_SPEED never releases the motors ("the aircraft will fall down with the
   motors off"), unless it falls faster than that later.
3. **stabilising**: with COM_THROW_EN the position controller skips the takeoff
   (TO 102-104, MPC 490-494): it flies the mode it is in from the first tick, with
   the thrust limits of flight (MPC_THR_MIN to MPC_THR_MAX, MPC 529-531).  The guide
   tests it in Position mode: sticks centred, that brakes and locks the altitude once
   the vertical speed is below MPC_HOLD_MAX_Z (0.6 m/s, MA 104-107, 159-161) and, with
   a position estimate, the position where it stopped; the yaw is a rate of 0 until
   the spin has died down (below 0.5 rad/s), then its heading is locked.  **Without a
   position** Position mode cannot be selected or armed (it requires a local
   position, MR 71-76), so the pilot arms in Altitude mode (which needs only an
   altitude, MR 65-69): level attitude, height held, no horizontal hold
   (:mod:`sim.contenders.estimator`).  PX4 therefore flies every throw, GPS or not.
4. **holding** once the altitude (and, with GPS, the position) is locked.

The vertical loop (:func:`px4_thrust`) is PositionControl's: the velocity PID's
acceleration, unclamped (PC 140-152; the integrator within 1 g, PC 143), becomes a
thrust vector along the tilt-limited body z axis with the collective at least
MPC_THR_MIN (PC 204-222, MPC_ACC_DECOUPLE = 1: the tilt ignores the vertical
acceleration); the vertical thrust is then saturated at what MPC_THR_MAX leaves after
a horizontal margin MPC_THR_XY_MARG, the horizontal at what is left (PC 160-183); the
vertical integrator stops while saturated (PC 154-158).  The hover thrust is taken as
known (``m g``).  The attitude loop turns the thrust vector the short way (PX4's
quaternion attitude control, heading weighted by MC_YAW_WEIGHT 0.4) with the rate
limits MC_ROLLRATE_MAX = MC_PITCHRATE_MAX = 220 deg/s and MC_YAWRATE_MAX = 200 deg/s.

Departures (stated in the shoot-out report): where the altitude is first locked.
While the vehicle is held the flight task is already running and may lock the
altitude in the hand (MA 159-161); we lock it where the vehicle stops after the
release, as the guide's flights show.  The smoothed stick trajectory (MPC_POS_MODE 4)
is at rest and not modelled; the horizontal lock uses 0.3 m/s; rate loops are ours.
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
    rate_reset,
    rate_setpoint,
    rate_torque,
    vertical_accel,
)

Array = npt.NDArray[np.float64]

STOPPED = 0.3
"""[m/s] below this horizontal speed the brake counts as done and the position is locked."""
YAW_LOCK_RATE = 0.5
"""[rad/s] the heading is locked once the yaw rate is below this."""


@jit
def px4_launch_state(cp: Array, cs: Array, t: float, v: Vec3) -> int:
    """MulticopterThrowLaunch's state change for one tick (TL 57-86); returns the (new) stage.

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
def px4_thrust(p: Array, cp: Array, ax: float, ay: float, az: float) -> tuple[Vec3, float]:
    """Thrust direction (unit, world) and collective [N] of an acceleration set-point [m/s^2].

    ``PositionControl::_accelerationControl`` (PC 204-222) then the saturation of
    ``_velocityControl`` (PC 160-183), in newtons (the hover thrust ``m g``).
    """
    g = p[L.P_G]
    m = p[L.P_MASS]
    f_max = cp[C.CP_THR_MAX] * p[L.P_FMAX]
    f_min = cp[C.CP_THR_MIN] * p[L.P_FMAX]
    # body z from the horizontal acceleration and gravity alone (MPC_ACC_DECOUPLE), tilt-limited
    n = math.sqrt(ax * ax + ay * ay + g * g)
    bx, by, bz = ax / n, ay / n, g / n
    cmin = math.cos(cp[C.CP_TILT_MAX])
    if bz < cmin:
        h = math.sqrt(bx * bx + by * by)
        s = math.sqrt(1.0 - cmin * cmin) / h
        bx, by, bz = bx * s, by * s, cmin
    collective = max(m * (g + az) / bz, f_min)
    tx, ty, tz = bx * collective, by * collective, bz * collective
    # vertical first, keeping a horizontal margin; then the horizontal in what is left
    txy = math.sqrt(tx * tx + ty * ty)
    margin = min(txy, cp[C.CP_THR_XY_MARG] * p[L.P_FMAX])
    tz = min(tz, math.sqrt(max(f_max * f_max - margin * margin, 0.0)))
    left = math.sqrt(max(f_max * f_max - tz * tz, 0.0))
    if txy > left:
        tx, ty = tx * left / txy, ty * left / txy
    F = math.sqrt(tx * tx + ty * ty + tz * tz)
    if F <= 0.0:
        return (0.0, 0.0, 1.0), 0.0
    return (tx / F, ty / F, tz / F), F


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
        rate_reset(cs, w)
        return zero, 0.0, q, z, False
    if (stage == C.ST_UPRIGHT or stage == C.ST_HOLD) and t >= t_land:
        stage = C.ST_LAND
        cs[C.CS_STAGE] = stage
        cs[C.CS_T_STAGE] = t
        cs[C.CS_Z_HOLD] = 1.0
        cs[C.CS_TARGET + 2] = z
    # vertical: brake, then lock the altitude where it stopped (MA 104-107, 159-161)
    if cs[C.CS_Z_HOLD] == 0.0 and abs(vz) < cp[C.CP_HOLD_Z]:
        cs[C.CS_Z_HOLD] = 1.0
        cs[C.CS_TARGET + 2] = z
    if stage == C.ST_LAND:
        cs[C.CS_TARGET + 2] = max(cs[C.CS_TARGET + 2] - cp[C.CP_V_LAND] * dt, -1.0)
    z_t = cs[C.CS_TARGET + 2] if cs[C.CS_Z_HOLD] != 0.0 else z
    a_lo = cp[C.CP_THR_MIN] * p[L.P_FMAX] / p[L.P_MASS] - g
    a_hi = cp[C.CP_THR_MAX] * p[L.P_FMAX] / p[L.P_MASS] - g
    az = vertical_accel(cp, cs, z_t, z, vz, 0.0, dt, a_lo, a_hi)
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
    t_d, F = px4_thrust(p, cp, ax, ay, az)
    if math.isnan(cs[C.CS_YAW_T]) and abs(w[2]) < YAW_LOCK_RATE:
        cs[C.CS_YAW_T] = heading(q)
    hold = not math.isnan(cs[C.CS_YAW_T])
    yaw = cs[C.CS_YAW_T] if hold else heading(q)
    w_sp = rate_setpoint(cp, q, t_d, hold, yaw)
    tau = rate_torque(p, cp, cs, w_sp, w, dt)
    if stage == C.ST_LAND and landed(cs, z, vz, dt):
        cs[C.CS_STAGE] = C.ST_LANDED
        cs[C.CS_T_STAGE] = t
    return tau, F, attitude_target(t_d, yaw), z_t, True
