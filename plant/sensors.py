"""Sensor models: IMU, attitude estimate, ultrasonic altimeter, and the altitude Kalman filter.

All noise comes from :mod:`plant.rng` with an explicit per-vehicle seed and a
counter the caller owns (``ctr``, a 1-element uint64 array), so a vehicle's
measurements depend only on its seed.

IMU (REP-145): the accelerometer reads the specific force in body axes (free
fall 0, level at rest ``+g`` on z), plus white noise, clipped at
``acc_range``; the gyro reads the body rate plus a constant bias plus white
noise, clipped at ``gyro_range``.

Altimeter: an ultrasonic range along body -z to the ground plane,
``r = z / cos(tilt)``, valid only while ``cos(tilt) >= cos(cone)`` and
``r <= range_max``; the filter receives ``r cos(tilt)`` with the estimated
tilt.  ``range_min`` (0.2 m on the AR.Drone) is *not* modelled as a blind zone:
the AR.Drone firmware reports heights down to the ground (about 0 when
landed), and the controller's landing reset (``z <= z_land = 0.1`` m) needs
them; with a blind zone the filter, on the accelerometer alone, drifts after
touchdown and the vehicle lifts off again.

Kalman filter for ``(z, z_dot)`` (the paper's Fig. 15 filter; the paper does
not print it, so this is our choice, documented): a constant-acceleration-input
model driven by the accelerometer, ``z_ddot = (q (x) a (x) q*)_z - g``,
predicted at every controller tick with process noise of white acceleration
``kf_acc_sigma`` [m/s^2] (discrete white-noise-acceleration ``Q``), corrected by
each valid sonar sample with variance ``alt_noise^2``.  It starts on the ground,
``(0, 0)``, as the vehicle does.  Driven by the accelerometer it keeps a good
estimate while the sonar is blind (inverted, tilted past the cone, below its
minimum range on the ground, or out of range), where a constant-velocity model
would lose gravity during the free fall.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import Quat, Vec3, from_axis_angle, qmul, qnormalize, rotate
from plant import layout as X
from plant.rng import normal

Array = npt.NDArray[np.float64]
U64Array = npt.NDArray[np.uint64]

# Kalman filter memory (per vehicle): estimate and covariance
KF_Z = 0
KF_ZD = 1
KF_P11 = 2
KF_P12 = 3
KF_P22 = 4
N_KF = 5
KF_P0 = 1e-4
"""Initial variance of z [m^2] and z_dot [m^2/s^2]: it starts known, on the ground."""


@jit
def draw(seed: np.uint64, ctr: U64Array) -> float:
    """The next standard normal of stream ``seed`` (advances ``ctr[0]``)."""
    v = normal(seed, ctr[0])
    ctr[0] += np.uint64(1)
    return v


@jit
def _clip(v: float, limit: float) -> float:
    return min(max(v, -limit), limit)


@jit
def sample_imu(
    pp: Array, sc: Array, f: Vec3, w: Vec3, bias: Vec3, seed: np.uint64, ctr: U64Array
) -> tuple[Vec3, Vec3]:
    """One IMU sample: (specific force [m/s^2], body rate [rad/s]), with noise and clipping."""
    sa = sc[X.SC_ACC_NOISE]
    sg = sc[X.SC_GYRO_NOISE]
    ar = pp[X.PP_ACC_RANGE]
    gr = pp[X.PP_GYRO_RANGE]
    acc = (
        _clip(f[0] + sa * draw(seed, ctr), ar),
        _clip(f[1] + sa * draw(seed, ctr), ar),
        _clip(f[2] + sa * draw(seed, ctr), ar),
    )
    gyro = (
        _clip(w[0] + bias[0] + sg * draw(seed, ctr), gr),
        _clip(w[1] + bias[1] + sg * draw(seed, ctr), gr),
        _clip(w[2] + bias[2] + sg * draw(seed, ctr), gr),
    )
    return acc, gyro


@jit
def estimate_attitude(sc: Array, q: Quat, seed: np.uint64, ctr: U64Array) -> Quat:
    """The attitude fed to the controller: the truth rotated by white noise of ``att_noise`` rad."""
    s = sc[X.SC_ATT_NOISE]
    if s == 0.0:
        return q
    e = (s * draw(seed, ctr), s * draw(seed, ctr), s * draw(seed, ctr))
    return qnormalize(qmul(q, from_axis_angle(e)))


@jit
def sonar_range(pp: Array, z: float, q: Quat) -> float:
    """True ultrasonic range [m] to the ground, or NaN when the echo is lost."""
    cos_t = rotate(q, (0.0, 0.0, 1.0))[2]
    if cos_t < pp[X.PP_ALT_COS_CONE] or cos_t <= 0.0:
        return np.nan
    r = z / cos_t
    if r > pp[X.PP_ALT_MAX]:
        return np.nan
    return max(r, 0.0)


@jit
def kf_reset(kf: Array, z: float, z_dot: float) -> None:
    """Start the filter at a known height and vertical speed."""
    kf[KF_Z] = z
    kf[KF_ZD] = z_dot
    kf[KF_P11] = KF_P0
    kf[KF_P12] = 0.0
    kf[KF_P22] = KF_P0


@jit
def kf_predict(kf: Array, a_z: float, dt: float, sigma_a: float) -> None:
    """Propagate by ``dt`` [s] with vertical acceleration ``a_z`` [m/s^2]."""
    z, zd = kf[KF_Z], kf[KF_ZD]
    kf[KF_Z] = z + zd * dt + 0.5 * a_z * dt * dt
    kf[KF_ZD] = zd + a_z * dt
    p11, p12, p22 = kf[KF_P11], kf[KF_P12], kf[KF_P22]
    q = sigma_a * sigma_a
    # P = F P F^T + Q, F = [[1, dt], [0, 1]], Q = q [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]
    kf[KF_P11] = p11 + 2.0 * dt * p12 + dt * dt * p22 + q * dt**4 / 4.0
    kf[KF_P12] = p12 + dt * p22 + q * dt**3 / 2.0
    kf[KF_P22] = p22 + q * dt * dt


@jit
def kf_update(kf: Array, z_meas: float, r_var: float) -> None:
    """Correct with an altitude measurement ``z_meas`` [m] of variance ``r_var`` [m^2]."""
    p11, p12, p22 = kf[KF_P11], kf[KF_P12], kf[KF_P22]
    s = p11 + r_var
    k1 = p11 / s
    k2 = p12 / s
    innov = z_meas - kf[KF_Z]
    kf[KF_Z] += k1 * innov
    kf[KF_ZD] += k2 * innov
    kf[KF_P11] = (1.0 - k1) * p11
    kf[KF_P12] = (1.0 - k1) * p12
    kf[KF_P22] = p22 - k2 * p12


@jit
def vertical_acceleration(pp: Array, q_est: Quat, acc: Vec3) -> float:
    """``(q (x) a (x) q*)_z - g`` [m/s^2]: the filter's input from a specific-force sample."""
    return float(rotate(q_est, acc)[2] - pp[X.PP_G])


@jit
def draw_bias(sc: Array, seed: np.uint64, ctr: U64Array) -> Vec3:
    """The gyro's constant bias for one vehicle [rad/s], ``gyro_bias`` standard deviation."""
    s = sc[X.SC_GYRO_BIAS]
    return (s * draw(seed, ctr), s * draw(seed, ctr), s * draw(seed, ctr))
