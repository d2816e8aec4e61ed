"""The contenders' navigation: a GPS receiver model and the horizontal position filter.

ArduPilot's and PX4's throw modes need a velocity and a position, which the
paper's controller does not.  Their estimators (EKF3, EKF2) are not modelled;
this is the simplest estimator that has the properties the throw logic relies
on, built from the same simulated sensors every contender gets:

* attitude: the attitude estimate the paper's controller is fed
  (:func:`plant.sensors.estimate_attitude`: the truth rotated by
  ``sensors.attitude_noise``); no contender gets a better or worse one;
* vertical (``z``, ``v_z``): the closed loop's altitude Kalman filter
  (:mod:`plant.sensors`: the accelerometer's vertical specific force minus g,
  corrected by the sonar), the same numbers the paper's controller gets;
* horizontal (``x``, ``v_x``, ``y``, ``v_y``): per axis the same two-state filter
  (:func:`plant.sensors.kf_predict`), driven by the world-frame acceleration
  ``(q (x) a (x) q*)_{x,y}`` at every controller tick (dead reckoning), and, in
  the GPS setting, corrected by each fix: position (``gps.position_noise``) and
  velocity (``gps.velocity_noise``) at ``gps.rate``, white, without latency.

How it drifts: between fixes (or always, without GPS) the horizontal channel is
a double integrator of the acceleration error ``e_a``: ``e_v(t) = e_v0 + int e_a``,
``e_p(t) = e_p0 + e_v0 t + int int e_a``; a constant error gives ``e_a t`` and
``e_a t^2 / 2`` exactly (``tests/sim/test_contenders.py`` checks it), white
accelerometer noise ``sigma_a`` at tick ``dt`` a random walk of
``sigma_a sqrt(dt t)`` in velocity, an attitude error ``d_theta`` an
acceleration error ``g d_theta``.  Without GPS the estimate is reported *not
valid* (``nav_ok = 0``), as EKF3 and EKF2 report no horizontal position without
an absolute aid: ArduPilot's throw mode then never detects a throw (its user
documentation: "This mode requires GPS"); PX4's EKF2 fuses a constant fake
position while it has no aiding, so its horizontal velocity stays near zero:
the PX4 contender reads 0 for ``v_x``, ``v_y`` then, and its position mode flies
as altitude mode (level, no horizontal hold), as PX4 falls back to.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import Quat, Vec3, rotate
from plant.sensors import KF_P0, KF_Z, KF_ZD, draw, kf_predict, kf_reset, kf_update
from sim.contenders import layout as C

Array = npt.NDArray[np.float64]
U64Array = npt.NDArray[np.uint64]

GPS_STREAM = np.uint64(1) << np.uint64(60)
"""First counter of a vehicle's GPS noise: far past what its IMU and sonar draw, so
a GPS receiver never shifts the noise the other sensors see (every contender flies
the same sensor noise)."""


@jit
def nav_reset(cs: Array, x: float, y: float) -> None:
    """Start the horizontal filter at rest at a known position (the vehicle on the ground)."""
    kf_reset(cs[C.CS_NAV : C.CS_NAV + C.N_NAV], x, 0.0)
    kf_reset(cs[C.CS_NAV + C.N_NAV : C.CS_NAV + 2 * C.N_NAV], y, 0.0)


@jit
def kf_update_velocity(kf: Array, v_meas: float, r_var: float) -> None:
    """Correct a ``(p, v)`` filter with a velocity measurement of variance ``r_var``."""
    p11, p12, p22 = kf[2], kf[3], kf[4]
    s = p22 + r_var
    k1 = p12 / s
    k2 = p22 / s
    innov = v_meas - kf[KF_ZD]
    kf[KF_Z] += k1 * innov
    kf[KF_ZD] += k2 * innov
    kf[2] = p11 - k1 * p12
    kf[3] = p12 - k1 * p22
    kf[4] = p22 - k2 * p22


@jit
def nav_predict(cs: Array, q: Quat, acc: Vec3, dt: float, sigma_a: float) -> None:
    """Dead-reckon the horizontal filter by ``dt`` with the world acceleration of ``acc``."""
    a = rotate(q, acc)  # specific force in the world; gravity acts on z only
    kf_predict(cs[C.CS_NAV : C.CS_NAV + C.N_NAV], a[0], dt, sigma_a)
    kf_predict(cs[C.CS_NAV + C.N_NAV : C.CS_NAV + 2 * C.N_NAV], a[1], dt, sigma_a)


@jit
def nav_fix(cs: Array, cp: Array, fix: Array) -> None:
    """Correct the horizontal filter with a GPS fix ``(x, y, vx, vy)``."""
    rp = max(cp[C.CP_GPS_POS_NOISE] ** 2, KF_P0)
    rv = max(cp[C.CP_GPS_VEL_NOISE] ** 2, KF_P0)
    for k in range(2):
        kf = cs[C.CS_NAV + k * C.N_NAV : C.CS_NAV + (k + 1) * C.N_NAV]
        kf_update(kf, fix[k], rp)
        kf_update_velocity(kf, fix[2 + k], rv)


@jit
def gps_fix(cp: Array, x: Array, seed: np.uint64, ctr: U64Array, fix: Array) -> None:
    """The GPS receiver: true horizontal position and velocity plus white noise.

    ``x`` is the plant state (:mod:`plant.layout`: position at 0, velocity at 3);
    ``ctr`` the vehicle's GPS counter (start it at :data:`GPS_STREAM`).
    """
    sp, sv = cp[C.CP_GPS_POS_NOISE], cp[C.CP_GPS_VEL_NOISE]
    fix[0] = x[0] + sp * draw(seed, ctr)
    fix[1] = x[1] + sp * draw(seed, ctr)
    fix[2] = x[3] + sv * draw(seed, ctr)
    fix[3] = x[4] + sv * draw(seed, ctr)


@jit
def nav_state(cs: Array) -> tuple[float, float, float, float]:
    """Estimated ``(x, y, v_x, v_y)``."""
    o = C.CS_NAV
    n = C.N_NAV
    return (cs[o + KF_Z], cs[o + n + KF_Z], cs[o + KF_ZD], cs[o + n + KF_ZD])


@jit
def nav_valid(cp: Array) -> bool:
    """Whether the horizontal estimate counts as valid (GPS-aided)."""
    return cp[C.CP_GPS] != 0.0 and cp[C.CP_GPS_PERIOD] > 0.0 and math.isfinite(cp[C.CP_GPS_PERIOD])
