"""The rigid body, rotors and ESCs against closed forms (not against themselves)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import ControllerParams
from controller.laws import mix
from controller.quaternion import rotate
from plant import layout as X
from plant.dynamics import (
    MODE_FLIGHT,
    body_wrench,
    gate_motors,
    rk4_step,
    specific_force,
    step_many,
)
from plant.params import pack_airframe

G = 9.81


def _airframe(**changes: object) -> np.ndarray:
    air = dataclasses.replace(ControllerParams().airframe, **changes)
    return pack_airframe(air)


def _state(q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0), p=(0.0, 0.0, 0.0), v=(0.0, 0.0, 0.0),
           rotors=(0.0, 0.0, 0.0, 0.0)) -> np.ndarray:  # fmt: skip
    x = np.zeros(X.N_X)
    x[X.X_P : X.X_P + 3] = p
    x[X.X_V : X.X_V + 3] = v
    x[X.X_Q : X.X_Q + 4] = q
    x[X.X_W : X.X_W + 3] = w
    x[X.X_M : X.X_M + 4] = rotors
    return x


def _run(pp: np.ndarray, x: np.ndarray, cmd: tuple[float, ...], dt: float, n: int) -> np.ndarray:
    for _ in range(n):
        rk4_step(pp, x, cmd, dt, MODE_FLIGHT)
    return x


def test_free_fall_is_exact_parabola() -> None:
    """Motors off, no drag: z = z0 + v0 t - g t^2 / 2; RK4 integrates a quadratic exactly."""
    pp = _airframe(drag=(0.0, 0.0, 0.0))
    x = _state(p=(0.3, -0.2, 2.0), v=(1.0, 0.5, 3.0), q=(0.6, 0.0, 0.8, 0.0))
    t = 1.25
    _run(pp, x, (0.0, 0.0, 0.0, 0.0), 0.001, 1250)
    assert x[X.X_P + 2] == pytest.approx(2.0 + 3.0 * t - 0.5 * G * t * t, abs=1e-12)
    assert x[X.X_V + 2] == pytest.approx(3.0 - G * t, abs=1e-12)
    assert x[X.X_P] == pytest.approx(0.3 + 1.0 * t, abs=1e-12)
    assert x[X.X_P + 1] == pytest.approx(-0.2 + 0.5 * t, abs=1e-12)


def _energy_momentum(pp: np.ndarray, x: np.ndarray) -> tuple[float, np.ndarray]:
    J = pp[X.PP_J : X.PP_J + 3]
    w = x[X.X_W : X.X_W + 3]
    h_body = J * w
    q = tuple(x[X.X_Q : X.X_Q + 4])
    return 0.5 * float(np.dot(w, J * w)), np.asarray(rotate(q, tuple(h_body)))


def test_torque_free_spin_conserves_energy_and_angular_momentum() -> None:
    """Euler's equations with tau = 0: kinetic energy and world angular momentum are invariants."""
    pp = _airframe(drag=(0.0, 0.0, 0.0))
    x = _state(q=(0.9, 0.1, -0.3, 0.3) / np.linalg.norm((0.9, 0.1, -0.3, 0.3)), w=(4.0, 0.7, -6.0))
    e0, h0 = _energy_momentum(pp, x)
    _run(pp, x, (0.0, 0.0, 0.0, 0.0), 0.001, 3000)
    e1, h1 = _energy_momentum(pp, x)
    assert e1 == pytest.approx(e0, rel=1e-8)
    np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-9 * np.linalg.norm(h0))
    # the spin actually moved: the body rate is not constant for an asymmetric body
    assert np.linalg.norm(x[X.X_W : X.X_W + 3] - (4.0, 0.7, -6.0)) > 0.1


def test_axisymmetric_spin_precesses_at_the_closed_form_rate() -> None:
    """Jx = Jy: the body rate's x-y part turns at (Jz - Jx)/Jx * wz (a textbook closed form)."""
    pp = _airframe(drag=(0.0, 0.0, 0.0), inertia=(2e-3, 2e-3, 5e-3))
    w0 = (1.0, 0.0, 8.0)
    x = _state(w=w0)
    t = 0.5
    _run(pp, x, (0.0, 0.0, 0.0, 0.0), 0.001, 500)
    lam = (5e-3 - 2e-3) / 2e-3 * 8.0
    np.testing.assert_allclose(
        x[X.X_W : X.X_W + 3], (math.cos(lam * t), math.sin(lam * t), 8.0), atol=1e-9
    )


def test_motor_lag_step_response() -> None:
    """w(t) = w_c (1 - exp(-t / tau_motor)) from rest.

    RK4 on this linear ODE is exactly ``w_k = w_c (1 - R(z)^k)``, ``R`` the degree-4
    Taylor polynomial of exp at ``z = -dt / tau`` (checked to rounding), and that is
    within 1e-6 of the exponential.
    """
    pp = _airframe()
    x = _state()
    tau = pp[X.PP_TAU_M]
    wc = 300.0
    dt = 0.001
    z = -dt / tau
    R = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    for k in range(1, 121):
        _run(pp, x, (wc, wc, wc, wc), dt, 1)
        assert x[X.X_M] == pytest.approx(wc * (1.0 - R**k), rel=1e-12)
        assert x[X.X_M] == pytest.approx(wc * (1.0 - math.exp(-k * dt / tau)), rel=1e-6)


def test_rotor_wrench_matches_the_mixer_it_was_commanded_by() -> None:
    """Steady rotors at sqrt(f / k_f) for the mixer's f give back its (tau, F): one geometry."""
    params = ControllerParams()
    p = tuple(params.pack())  # the parameter tuple the laws take
    pp = pack_airframe(params.airframe)
    rng = np.random.default_rng(3)
    for _ in range(20):
        tau = tuple(rng.uniform(-0.05, 0.05, 3))
        F = float(rng.uniform(3.0, 5.0))
        f = mix(p, tau, F)
        x = _state(rotors=tuple(math.sqrt(fi / pp[X.PP_KF]) for fi in f))
        force, torque = body_wrench(pp, x)
        assert force[2] == pytest.approx(F, rel=1e-12)
        assert force[0] == 0.0 and force[1] == 0.0
        np.testing.assert_allclose(torque, tau, atol=1e-12)


def test_specific_force_is_zero_in_free_fall_and_thrust_over_mass_in_flight() -> None:
    pp = _airframe()
    assert specific_force(pp, _state(q=(0.0, 1.0, 0.0, 0.0))) == (0.0, 0.0, 0.0)
    w = math.sqrt(1.0 / pp[X.PP_KF])  # 1 N per rotor
    f = specific_force(pp, _state(rotors=(w, w, w, w)))
    assert f[2] == pytest.approx(4.0 / pp[X.PP_MASS], rel=1e-12)


def test_linear_drag_is_body_axis() -> None:
    pp = _airframe(drag=(0.1, 0.2, 0.3))
    x = _state(v=(1.0, 0.0, 0.0), q=(math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)))
    force, _ = body_wrench(pp, x)  # yawed 90 deg: world x is body -y
    np.testing.assert_allclose(force, (0.0, 0.2, 0.0), atol=1e-15)


def test_esc_dead_time_then_commands_pass_clamped() -> None:
    pp = _airframe(esc_startup=0.5)
    esc = np.full(5, np.nan)
    esc[4] = 0.0
    big = 10 * pp[X.PP_WMAX]
    dt = 0.001
    out = [gate_motors(pp, esc, k * dt, dt, (100.0, 100.0, big, 0.0)) for k in range(700)]
    assert all(o == (0.0, 0.0, 0.0, 0.0) for o in out[:500])
    assert out[500][:3] == (100.0, 100.0, pp[X.PP_WMAX])
    assert out[500][3] == 0.0  # commanded off


def test_escs_start_together_even_if_one_motor_is_first_commanded_later() -> None:
    """The motors are enabled as a set: one first commanded later pays no second dead time."""
    pp = _airframe(esc_startup=0.5)
    esc = np.full(5, np.nan)
    esc[4] = 0.0
    dt = 0.001
    for k in range(600):  # motor 1 held at zero by the mixer for 0.6 s
        gate_motors(pp, esc, k * dt, dt, (0.0, 100.0, 100.0, 100.0))
    assert gate_motors(pp, esc, 0.6, dt, (100.0,) * 4) == (100.0,) * 4


def test_esc_disarm_after_all_off_restarts_the_dead_time() -> None:
    pp = _airframe(esc_startup=0.2)
    esc = np.full(5, np.nan)
    esc[4] = 0.0
    dt = 0.001
    on = (100.0,) * 4
    for k in range(300):
        gate_motors(pp, esc, k * dt, dt, on)
    assert gate_motors(pp, esc, 0.3, dt, on) == on
    for k in range(301, 600):  # 0.3 s all off: the ESCs disarm
        gate_motors(pp, esc, k * dt, dt, (0.0,) * 4)
    assert gate_motors(pp, esc, 0.6, dt, on) == (0.0,) * 4


def test_batched_step_equals_single_vehicle() -> None:
    """step_many (parallel, per-vehicle airframes) is rk4_step per vehicle, to the bit."""
    rng = np.random.default_rng(7)
    n = 64
    base = ControllerParams().airframe
    pps = np.stack(
        [
            pack_airframe(dataclasses.replace(base, mass=base.mass * s))
            for s in rng.uniform(0.8, 1.2, n)
        ]
    )
    xs = np.zeros((n, X.N_X))
    for i in range(n):
        q = rng.normal(size=4)
        xs[i] = _state(
            q=tuple(q / np.linalg.norm(q)),
            w=tuple(rng.normal(0, 5, 3)),
            v=tuple(rng.normal(0, 2, 3)),
            rotors=tuple(rng.uniform(0, 400, 4)),
        )
    cmds = rng.uniform(0, 450, (n, 4))
    single = xs.copy()
    for i in range(n):
        _run(pps[i], single[i], tuple(cmds[i]), 0.001, 50)
    step_many(pps, xs, cmds, 0.001, 50)
    np.testing.assert_allclose(xs, single, rtol=0, atol=1e-12)
    assert np.array_equal(xs, single)
