"""Ground contact: the plane ``z = 0`` (world ENU), resting, landing and crashing.

Contact is an event, not a spring (a stiff spring would need a far smaller
step than RK4 at 1 kHz): when a flight step ends below the ground the vehicle
has touched down, with impact speed ``|v|``.  It *crashes* (frozen where it
lies, the outcome says so) if the impact is faster than ``crash_speed`` or it
arrives tilted more than ``crash_tilt`` from upright; otherwise it *lands*:
it settles on its feet (level, keeping its heading), at rest.  A vehicle at
rest stays put (its rigid body is not integrated; the accelerometer reads
``q* (x) g e3 (x) q``) until the rotors' vertical thrust exceeds its weight,
then it lifts off.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import Quat, Vec3, qconj, qnormalize, rotate
from plant import layout as X
from plant.leaf import leaf_jit

Array = npt.NDArray[np.float64]


@jit
def _quat(x: Array) -> Quat:
    return (x[X.X_Q], x[X.X_Q + 1], x[X.X_Q + 2], x[X.X_Q + 3])


@leaf_jit
def touchdown(sc: Array, x: Array) -> tuple[int, float]:
    """After a flight step: ``(phase, impact speed [m/s])``; phase stays FLIGHT above ground.

    On contact the state is changed in place: a landing settles level at rest on
    ``z = 0``, a crash stops the vehicle where it hit (``z = 0``).
    """
    if x[X.X_P + 2] >= 0.0:
        return X.PHASE_FLIGHT, np.nan
    speed = math.sqrt(x[X.X_V] ** 2 + x[X.X_V + 1] ** 2 + x[X.X_V + 2] ** 2)
    q = _quat(x)
    cos_tilt = rotate(q, (0.0, 0.0, 1.0))[2]
    x[X.X_P + 2] = 0.0
    for k in range(3):
        x[X.X_V + k] = 0.0
        x[X.X_W + k] = 0.0
    if speed > sc[X.SC_CRASH_SPEED] or cos_tilt < sc[X.SC_COS_CRASH_TILT]:
        return X.PHASE_CRASHED, speed
    level = qnormalize(
        (q[0], 0.0, 0.0, q[3]) if (q[0] != 0.0 or q[3] != 0.0) else (1.0, 0.0, 0.0, 0.0)
    )
    for k in range(4):
        x[X.X_Q + k] = level[k]
    return X.PHASE_GROUND, speed


@leaf_jit
def resting_specific_force(pp: Array, x: Array) -> Vec3:
    """The accelerometer of a vehicle held still (ground or crashed): ``q* (x) g e3 (x) q``."""
    return rotate(qconj(_quat(x)), (0.0, 0.0, pp[X.PP_G]))


@leaf_jit
def lifts_off(pp: Array, x: Array) -> bool:
    """True when the rotors' vertical thrust exceeds the weight (a level vehicle at rest)."""
    f = 0.0
    for i in range(4):
        w = x[X.X_M + i]
        f += pp[X.PP_KF] * w * abs(w)
    cos_tilt = rotate(_quat(x), (0.0, 0.0, 1.0))[2]
    return bool(f * cos_tilt > pp[X.PP_MASS] * pp[X.PP_G])
