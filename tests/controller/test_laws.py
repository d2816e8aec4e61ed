"""Torque (37), thrust (8), mixer (42) and motor speeds (47) against the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import layout as L
from controller.laws import altitude_reference, attitude_torque, mix, motor_speeds, thrust
from controller.params import ActuatorScaling, Airframe, ControllerParams, Gains
from controller.switches import spherical_bound

SI = ActuatorScaling.si()


def packed(**gains: object) -> tuple[float, ...]:
    """The parameter tuple the laws take (the compiled tick's ``params_tuple``)."""
    return tuple(ControllerParams(gains=Gains(**gains), scaling=SI).pack())  # type: ignore[arg-type]


def test_mixer_reproduces_paper_matrix_at_c_tau_1() -> None:
    l = 0.3
    h = l / 2  # the paper's moment arm is l/2
    af = Airframe(motor_xy=((-h, h), (h, -h), (-h, -h), (h, h)), c_tau=1.0, f_max=10.0)
    paper = (1 / (4 * l)) * np.array(
        [[2, 2, l, l], [-2, -2, l, l], [-2, 2, -l, l], [2, -2, -l, l]], dtype=float
    )
    np.testing.assert_allclose(af.mixer_matrix(), paper, atol=1e-12)


def test_mixer_inverts_the_allocation_when_unsaturated() -> None:
    af = Airframe()
    p = tuple(ControllerParams(airframe=af).pack())
    rng = np.random.default_rng(0)
    A = af.allocation_matrix()
    for _ in range(500):
        F = rng.uniform(2.0, 6.0)
        tau = rng.normal(0, 0.02, 3)
        f = np.asarray(mix(p, tuple(tau), F))
        if (f <= 0).any() or (f >= af.f_max).any():
            continue
        np.testing.assert_allclose(A @ f, [*tau, F], atol=1e-12)


def test_mixer_saturation_keeps_thrust_then_roll_pitch_then_yaw() -> None:
    af = Airframe()
    p = tuple(ControllerParams(airframe=af).pack())
    A = af.allocation_matrix()
    F = 4.2
    # a huge yaw demand: total thrust must not change, yaw gets what is left
    f = np.asarray(mix(p, (0.0, 0.0, 5.0), F))
    assert f.sum() == pytest.approx(F, abs=1e-12)
    assert (f >= 0).all() and (f <= af.f_max).all()
    # roll and yaw together beyond the limits: roll is served first, yaw after
    f = np.asarray(mix(p, (0.3, 0.0, 5.0), F))
    achieved = A @ f
    assert achieved[3] == pytest.approx(F, abs=1e-12)
    assert achieved[0] == pytest.approx(0.3, abs=1e-9)  # roll fully achieved
    assert 0 <= achieved[2] < 5.0  # yaw only partly
    # the naive clip (what the priority prevents) changes the total thrust
    naive = np.clip(af.mixer_matrix() @ [0.3, 0.0, 5.0, F], 0, af.f_max)
    assert abs(naive.sum() - F) > 0.1
    # an impossible roll/pitch demand is scaled keeping its direction, thrust kept
    f = np.asarray(mix(p, (3.0, -1.5, 0.0), F))
    achieved = A @ f
    assert achieved[3] == pytest.approx(F, abs=1e-12)
    assert achieved[0] / achieved[1] == pytest.approx(-2.0, rel=1e-9)


def test_motor_speeds_47() -> None:
    f = (1.0, 0.5, 0.0, 2.0)
    w = motor_speeds(f, 0.5, 8.048e-6)
    np.testing.assert_allclose(w, 0.5 * np.sqrt(np.asarray(f) / 8.048e-6))
    assert motor_speeds(f, 0.0, 8.048e-6) == (0.0, 0.0, 0.0, 0.0)


def test_pure_rate_damping_when_gamma_a_is_zero() -> None:
    p = packed()
    rng = np.random.default_rng(1)
    J = np.asarray(Airframe().inertia)
    kd1 = np.asarray(Gains().K_d1)
    kd2 = np.asarray(Gains().K_d2)
    for _ in range(200):
        w = rng.normal(0, 3, 3)
        err_a, err_b = rng.normal(0, 2, 3), rng.normal(0, 2, 3)
        ta = np.asarray(attitude_torque(p, 0.0, tuple(err_a), tuple(w)))
        tb = np.asarray(attitude_torque(p, 0.0, tuple(err_b), tuple(w)))
        np.testing.assert_array_equal(ta, tb)  # the attitude is ignored
        want = -kd1 * w - np.asarray(spherical_bound(tuple(kd2 * w))) + np.cross(w, J * w)
        np.testing.assert_allclose(ta, want, atol=1e-15)


def test_lyapunov_v1_decreases_23() -> None:
    """Along the closed loop of (21), V1 = |sigma|^2/2 decreases (23) for any state.

    With the paper's substitutions K3 = K1 J^-1, Kp = K4 K2, Kd1 = K3^-1 K2,
    Kd2 = K4 K1, sigma = K1 W + K2 theta and theta_dot = W.
    """
    rng = np.random.default_rng(2)
    J = np.asarray(Airframe().inertia)
    for _ in range(500):
        K1, K2, K4 = (rng.uniform(0.1, 3.0, 3) for _ in range(3))
        K3 = K1 / J
        p = tuple(
            ControllerParams(
                gains=Gains(K_p=tuple(K4 * K2), K_d1=tuple(K2 / K3), K_d2=tuple(K4 * K1)),  # type: ignore[arg-type]
                scaling=SI,
            ).pack()
        )
        w = rng.normal(0, 3, 3)
        theta = rng.normal(0, 1.5, 3)
        tau = np.asarray(attitude_torque(p, 1.0, tuple(theta), tuple(w)))
        w_dot = (tau - np.cross(w, J * w)) / J  # (6)
        sigma = K1 * w + K2 * theta
        sigma_dot = K1 * w_dot + K2 * w
        v1_dot = sigma @ sigma_dot
        assert v1_dot < 0 or np.linalg.norm(sigma) < 1e-12
        # and it is exactly (23): -sigma . K3 Gamma(K4 sigma)
        want = -sigma @ (K3 * np.asarray(spherical_bound(tuple(K4 * sigma))))
        assert v1_dot == pytest.approx(want, rel=1e-9, abs=1e-12)


def test_thrust_law_8() -> None:
    params = ControllerParams(scaling=SI)
    p = tuple(params.pack())
    m, g = params.airframe.mass, 9.81
    # level, on target: hover thrust
    assert thrust(p, 1.0, 1.0, 0.0, 1.0) == pytest.approx(m * g)
    # tilted: divided by cos
    assert thrust(p, 1.0, 1.0, 0.0, 0.8) == pytest.approx(m * g / 0.8)
    # PD terms (SI): 0.5 m low and sinking at 0.2 m/s
    assert thrust(p, 0.5, 1.0, -0.2, 1.0) == pytest.approx(m * g + 0.6 * 0.5 + 0.25 * 0.2)
    # inverted: F_min; clamped to F_max
    assert thrust(p, 1.0, 1.0, 0.0, -1.0) == pytest.approx(params.F_min)
    assert thrust(p, 1.0, 1.0, 0.0, 1e-6) == pytest.approx(params.F_max)
    # no altimeter: hold the feed-forward
    assert thrust(p, math.nan, 1.0, math.nan, 1.0) == pytest.approx(m * g)


def test_fl_air_scaling_gives_the_spec_altitude_loop() -> None:
    params = ControllerParams()  # fl-air by default
    s = params.actuator_scaling
    m = params.airframe.mass
    wn = math.sqrt(s.thrust * 0.6 / m)
    zeta = s.thrust * 0.25 / (2 * m * wn)
    assert wn == pytest.approx(3.4, abs=0.1)  # SPEC: about 3.4 rad/s with damping 0.7
    assert zeta == pytest.approx(0.7, abs=0.02)
    assert s.torque[0] == pytest.approx(1.43, abs=0.01)  # roll unit close to 1 N m
    p = tuple(params.pack())
    assert thrust(p, 1.0, 1.0, 0.0, 1.0) == pytest.approx(m * 9.81)  # hover is consistent
    assert p[L.P_FSCALE] == pytest.approx(8.0)


def test_altitude_ramp_49_51() -> None:
    nan = math.nan
    assert altitude_reference(3.0, nan, nan, 0.3, 0.5) == 0.5  # before t_z0: z_usr
    assert altitude_reference(10.0, 10.0, 2.0, 0.3, 0.5) == 2.0  # z0 at t_z0
    assert altitude_reference(12.0, 10.0, 2.0, 0.3, 0.5) == pytest.approx(1.4)
    assert altitude_reference(30.0, 10.0, 2.0, 0.3, 0.5) == 0.5  # after t_zf: z_usr
