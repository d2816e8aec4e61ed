"""plant.bound against closed forms and scipy: free fall, full braking, torque-free rotation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controller.params import Airframe, G
from plant.bound import _free_rotation, max_torque, recoverable

NO_DRAG = dataclasses.replace(Airframe(), drag=(0.0, 0.0, 0.0), tau_motor=1e-6)
LEVEL = (1.0, 0.0, 0.0, 0.0)


def test_a_fall_with_no_thrust_lands_at_the_free_fall_speed() -> None:
    # no thrust within the run: touchdown at sqrt(v0^2 + 2 g z0) (the energy of a free fall)
    z0, vz0 = 1.3, 2.0
    _, speed = recoverable(NO_DRAG, z0, (0.0, 0.0, vz0), LEVEL, (0.0, 0.0, 0.0), 99.0, 10.0)
    assert speed == pytest.approx(math.sqrt(vz0**2 + 2 * G * z0), rel=2e-3)
    ok, _ = recoverable(NO_DRAG, 0.15, (0.0, 0.0, 0.0), LEVEL, (0.0, 0.0, 0.0), 99.0, 10.0)
    assert ok  # 1.7 m/s: a landing, not a crash (crash_speed 2 m/s)


@pytest.mark.parametrize("t_on", [0.2, 0.5, 0.8])
def test_full_braking_after_the_start_up_matches_the_closed_form(t_on: float) -> None:
    # dropped upright from rest: free fall for t_on, then full thrust (lag ~0): it stops
    # within g t_on^2 / 2 + (g t_on)^2 / (2 (F/m - g)); just above that height it never
    # lands, just below it hits the ground (at crash_speed 0.1 m/s: almost any contact)
    a = NO_DRAG
    brake = 4 * a.f_max / a.mass - G
    v = G * t_on
    need = 0.5 * G * t_on**2 + v * v / (2 * brake)
    rest = (0.0, 0.0, 0.0)
    assert recoverable(a, need * 1.01, rest, LEVEL, rest, t_on, 10.0, 0.1)[0]
    assert not recoverable(a, need * 0.97, rest, LEVEL, rest, t_on, 10.0, 0.1)[0]


def test_the_run_ending_first_counts_as_recoverable() -> None:
    rest = (0.0, 0.0, 0.0)
    # 20 m up and no thrust: the ground comes after 2.02 s
    assert recoverable(NO_DRAG, 20.0, rest, LEVEL, rest, 99.0, 1.5)[0]
    assert not recoverable(NO_DRAG, 20.0, rest, LEVEL, rest, 99.0, 2.5)[0]


def test_an_inverted_vehicle_needs_time_to_turn_over() -> None:
    # inverted and still: the same drop is recoverable upright and not inverted with the
    # torque of a 100x weaker rotor lever (the turn-over takes the time)
    rest = (0.0, 0.0, 0.0)
    inverted = (0.0, 1.0, 0.0, 0.0)
    weak = dataclasses.replace(
        NO_DRAG, motor_xy=tuple((0.01 * x, 0.01 * y) for x, y in NO_DRAG.motor_xy)
    )
    assert recoverable(weak, 1.0, rest, LEVEL, rest, 0.1, 5.0)[0]
    assert not recoverable(weak, 1.0, rest, inverted, rest, 0.1, 5.0)[0]
    assert recoverable(NO_DRAG, 1.0, rest, inverted, rest, 0.1, 5.0)[0]


def test_torque_free_rotation_agrees_with_scipy() -> None:
    j = (2.2376e-3, 2.9852e-3, 4.8037e-3)
    w0 = (3.0, -6.0, 5.0)
    q0 = (math.cos(0.3), math.sin(0.3), 0.0, 0.0)

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        qw, qx, qy, qz, wx, wy, wz = y
        jx, jy, jz = j
        dq = 0.5 * np.array([
            -qx * wx - qy * wy - qz * wz,
            qw * wx + qy * wz - qz * wy,
            qw * wy - qx * wz + qz * wx,
            qw * wz + qx * wy - qy * wx,
        ])  # fmt: skip
        dw = [
            -(wy * jz * wz - wz * jy * wy) / jx,
            -(wz * jx * wx - wx * jz * wz) / jy,
            -(wx * jy * wy - wy * jx * wx) / jz,
        ]
        return np.concatenate([dq, dw])

    sol = solve_ivp(rhs, (0.0, 0.7), [*q0, *w0], rtol=1e-10, atol=1e-12)
    q, w = _free_rotation(q0, w0, j, 0.7, 1e-3)
    ref = sol.y[:, -1]
    assert np.allclose(w, ref[4:], atol=1e-6)
    assert abs(abs(float(np.dot(q, ref[:4]))) - 1.0) < 1e-9


def test_max_torque_is_the_largest_over_the_thrust_box() -> None:
    a = Airframe()
    A = a.allocation_matrix()[:3]
    rng = np.random.default_rng(0)
    f = rng.uniform(0.0, a.f_max, size=(20000, 4))
    sampled = np.linalg.norm(f @ A.T, axis=1).max()
    best = max_torque(a)
    assert sampled <= best + 1e-12  # no thrust inside the box gives more
    grid = np.stack(np.meshgrid(*[np.linspace(0.0, a.f_max, 5)] * 4), -1).reshape(-1, 4)
    assert np.linalg.norm(grid @ A.T, axis=1).max() == pytest.approx(best, rel=1e-12)
    # the roll lever: two rotors at f_max on one side, 2 * 0.1785 * f_max, with the yaw
    # reaction of the pair on top
    assert best >= 2 * 0.1785 * a.f_max
