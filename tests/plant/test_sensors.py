"""IMU, altimeter, Kalman filter and random streams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import ControllerParams
from controller.quaternion import from_axis_angle
from plant import layout as X
from plant.ground import resting_specific_force
from plant.params import pack_airframe
from plant.rng import normal, uniform, vehicle_seeds
from plant.scenario import Scenario, Sensors
from plant.sensors import (
    KF_Z,
    KF_ZD,
    N_KF,
    kf_predict,
    kf_reset,
    kf_update,
    sample_imu,
    sonar_range,
)

PP = pack_airframe(ControllerParams().airframe)
G = 9.81


def _sc(**noise: float) -> np.ndarray:
    return Scenario(sensors=Sensors(**noise)).pack(ControllerParams().airframe)


def test_imu_reads_zero_in_free_fall_and_plus_g_at_rest() -> None:
    sc = _sc(acc_noise=0.0, gyro_noise=0.0)
    ctr = np.zeros(1, np.uint64)
    acc, gyro = sample_imu(
        PP, sc, (0.0, 0.0, 0.0), (0.1, 0.2, 0.3), (0.0, 0.0, 0.0), np.uint64(1), ctr
    )
    assert acc == (0.0, 0.0, 0.0)
    assert gyro == (0.1, 0.2, 0.3)
    x = np.zeros(X.N_X)
    x[X.X_Q] = 1.0
    assert resting_specific_force(PP, x) == pytest.approx((0.0, 0.0, G))
    x[X.X_Q : X.X_Q + 4] = (0.0, 1.0, 0.0, 0.0)  # upside down on the ground reads -g on z
    assert resting_specific_force(PP, x) == pytest.approx((0.0, 0.0, -G))


def test_imu_clips_at_the_airframe_ranges() -> None:
    sc = _sc(acc_noise=0.0, gyro_noise=0.0)
    ctr = np.zeros(1, np.uint64)
    acc, gyro = sample_imu(PP, sc, (100.0, -100.0, 1.0), (50.0, -50.0, 0.0), (0.0, 0.0, 0.0),
                           np.uint64(1), ctr)  # fmt: skip
    assert acc == (PP[X.PP_ACC_RANGE], -PP[X.PP_ACC_RANGE], 1.0)
    assert gyro == (PP[X.PP_GYRO_RANGE], -PP[X.PP_GYRO_RANGE], 0.0)


def test_imu_noise_and_bias_statistics() -> None:
    sc = _sc(acc_noise=0.2, gyro_noise=0.01)
    ctr = np.zeros(1, np.uint64)
    bias = (0.05, -0.02, 0.0)
    samples = np.array(
        [sum(sample_imu(PP, sc, (0.0, 0.0, G), (0.0, 0.0, 0.0), bias, np.uint64(9), ctr), ())
         for _ in range(20000)]
    )  # fmt: skip
    assert samples[:, 2].mean() == pytest.approx(G, abs=0.01)
    assert samples[:, 0].std() == pytest.approx(0.2, rel=0.03)
    assert samples[:, 3].mean() == pytest.approx(0.05, abs=5e-4)
    assert samples[:, 4].std() == pytest.approx(0.01, rel=0.03)


def test_sonar_range_along_body_z_and_invalid_past_the_cone() -> None:
    cone = math.acos(PP[X.PP_ALT_COS_CONE])
    level = (1.0, 0.0, 0.0, 0.0)
    assert sonar_range(PP, 1.5, level) == pytest.approx(1.5)
    tilt = 0.8 * cone
    q = from_axis_angle((tilt, 0.0, 0.0))
    assert sonar_range(PP, 1.5, q) == pytest.approx(1.5 / math.cos(tilt))
    assert math.isnan(sonar_range(PP, 1.5, from_axis_angle((1.01 * cone, 0.0, 0.0))))
    assert math.isnan(sonar_range(PP, 1.5, (0.0, 1.0, 0.0, 0.0)))  # inverted
    assert math.isnan(sonar_range(PP, PP[X.PP_ALT_MAX] + 0.1, level))
    assert sonar_range(PP, 0.0, level) == 0.0  # on the ground (see plant.sensors)


def test_kalman_filter_converges_on_a_constant_velocity_climb() -> None:
    """Truth z = 1 + 0.5 t, noisy sonar at 25 Hz, exact zero acceleration input at 200 Hz."""
    rng = np.random.default_rng(0)
    kf = np.zeros(N_KF)
    kf_reset(kf, 0.0, 0.0)  # starts wrong by 1 m and 0.5 m/s
    dt = 0.005
    sigma = 0.02
    for k in range(1, 2001):
        t = k * dt
        kf_predict(kf, 0.0, dt, 0.5)
        if k % 8 == 0:
            kf_update(kf, 1.0 + 0.5 * t + rng.normal(0, sigma), sigma**2)
    t = 2000 * dt
    assert kf[KF_Z] == pytest.approx(1.0 + 0.5 * t, abs=3 * sigma)
    assert kf[KF_ZD] == pytest.approx(0.5, abs=0.05)


def test_kalman_filter_predicts_free_fall_exactly() -> None:
    """With the accelerometer's -g as input and no measurement the prediction is the parabola."""
    kf = np.zeros(N_KF)
    kf_reset(kf, 2.0, 1.0)
    for _ in range(100):
        kf_predict(kf, -G, 0.005, 0.5)
    assert kf[KF_Z] == pytest.approx(2.0 + 1.0 * 0.5 - 0.5 * G * 0.25, abs=1e-12)
    assert kf[KF_ZD] == pytest.approx(1.0 - G * 0.5, abs=1e-12)


def test_random_streams_are_standard_and_independent_of_batch() -> None:
    seed = vehicle_seeds(5, [3])[0]
    u = np.array([uniform(seed, np.uint64(k)) for k in range(20000)])
    assert u.min() > 0.0 and u.max() < 1.0
    assert u.mean() == pytest.approx(0.5, abs=0.01)
    z = np.array([normal(seed, np.uint64(k)) for k in range(20000)])
    assert z.mean() == pytest.approx(0.0, abs=0.03)
    assert z.std() == pytest.approx(1.0, abs=0.02)
    # a throw's seed depends on (sweep seed, throw index) only
    assert vehicle_seeds(5, [0, 1, 2, 3])[3] == seed
    assert vehicle_seeds(5, [3, 9])[0] == seed
    assert vehicle_seeds(6, [3])[0] != seed
