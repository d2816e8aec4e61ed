"""One controller tick of a throw-mode contender: navigation, the mode's logic, the motors.

:func:`contender_tick` is what :func:`sim.kernel.run_vehicle` calls instead of
:func:`controller.kernel.step_kernel` when ``cp[CP_KIND]`` names a contender.  It
takes the same inputs the paper's controller gets (IMU sample, attitude estimate,
the altitude filter's ``z`` and ``z_dot``) plus the GPS fix of this tick, if
any, and fills the same Trace row (:func:`sim.contenders.control.fill_row`) and a
contender record row (:data:`sim.contenders.layout.CREC_COLUMNS`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import Quat, Vec3
from sim.contenders import layout as C
from sim.contenders.ardupilot import ardupilot_tick
from sim.contenders.control import fill_row, motor_commands
from sim.contenders.estimator import nav_fix, nav_predict, nav_reset, nav_state, nav_valid
from sim.contenders.px4 import px4_tick

Array = npt.NDArray[np.float64]


@jit
def contender_state(x0: float, y0: float) -> Array:
    """A contender armed and waiting, its horizontal filter at rest at ``(x0, y0)``."""
    cs = np.zeros(C.N_CS)
    cs[C.CS_STAGE] = C.ST_WAITING
    cs[C.CS_FF_T] = -np.inf
    cs[C.CS_YAW_T] = np.nan
    nav_reset(cs, x0, y0)
    return cs


@jit
def contender_tick(p: Array, cp: Array, cs: Array, t: float, acc: Vec3, w: Vec3, q: Quat,
                   z: float, z_dot: float, fix: Array, new_fix: bool, sigma_a: float,
                   t_land: float, row: Array, crec: Array) -> None:  # fmt: skip
    """Advance contender state ``cs`` to ``t`` [s]; fill Trace ``row`` and record ``crec``.

    ``fix`` is ``(x, y, vx, vy)`` of a GPS fix, used when ``new_fix``; ``sigma_a``
    the horizontal filter's process noise [m/s^2]; ``t_land`` when the pilot lands.
    """
    if cs[C.CS_STARTED] == 0.0:
        dt = 0.0
        cs[C.CS_STARTED] = 1.0
    else:
        dt = t - cs[C.CS_T_PREV]
    cs[C.CS_T_PREV] = t
    if dt > 0.0:
        nav_predict(cs, q, acc, dt, sigma_a)
    ok = nav_valid(cp)
    if new_fix and ok:
        nav_fix(cs, cp, fix)
    nav = nav_state(cs)
    if cp[C.CP_KIND] == C.KIND_PX4:
        tau, F, q_d, z_d, on = px4_tick(p, cp, cs, t, dt, acc, w, q, z, z_dot, nav, ok, t_land)
    else:
        tau, F, q_d, z_d, on = ardupilot_tick(p, cp, cs, t, dt, acc, w, q, z, z_dot, nav, ok,
                                              t_land)  # fmt: skip
    f, omega = motor_commands(p, tau, F)
    fill_row(p, cs, row, t, dt, acc, w, q, z, z_dot, q_d, z_d, tau, F, f, omega, on)
    crec[C.R_STAGE] = cs[C.CS_STAGE]
    crec[C.R_EST_P], crec[C.R_EST_P + 1], crec[C.R_EST_P + 2] = nav[0], nav[1], z
    crec[C.R_EST_V], crec[C.R_EST_V + 1], crec[C.R_EST_V + 2] = nav[2], nav[3], z_dot
    crec[C.R_NAV_OK] = 1.0 if ok else 0.0
    crec[C.R_GPS_FIX] = 1.0 if new_fix and ok else 0.0
    for k in range(3):
        crec[C.R_TARGET + k] = cs[C.CS_TARGET + k]
    crec[C.R_TARGET + 2] = z_d
