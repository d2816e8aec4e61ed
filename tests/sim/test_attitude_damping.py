"""Why paper-test-2 used to ring after the handover, and that the calibrated ardrone2 does not.

The roll loop of (37) with Table I is, for small errors, ``J s^2 theta = -S (k_p theta +
k_d s theta)`` behind the rotors' first-order lag ``tau`` and the 200 Hz zero-order
hold, with ``k_p = (2/pi) K_p`` and ``k_d = K_d1 + (2/pi) K_d2`` in law units and ``S``
the fl-air torque unit.  Without the hold, Routh-Hurwitz on ``J tau s^3 + J s^2 + S k_d
s + S k_p`` gives stability only while ``tau < k_d / k_p = 38 ms``, whatever ``S`` and
``J``: Li's 30 ms motors leave the loop at 78 % of that limit, damping ratio 0.008 at 6.5
Hz, which is the ringing issue 10 measured (113 -> 18 deg/s over 6 s).  The paper's
vehicle handed over 0.4 s after its free fall (gamma_Omega needs |Omega| < 45 deg/s), so
its loop was well damped: the ardrone2 preset's 15 ms gives 0.21.  These tests check the
closed loop (the plant and the compiled controller, a 9 deg roll step in hover) against
that linearisation, computed here independently of the toolkit.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy.linalg import expm

from controller import ControllerParams, Gains
from plant.builtin import paper_test_1
from plant.scenario import JoystickKey
from sim import simulate

STEP_T = 13.0


def linear_damping(tau: float, S: float, J: float, g: Gains, rate: float = 200.0) -> float:
    """Damping ratio of the least damped pole of the sampled roll loop (ZOH at ``rate``)."""
    kp = S * (2 / math.pi) * g.K_p[0]
    kd = S * (g.K_d1[0] + (2 / math.pi) * g.K_d2[0])
    A = np.array([[0, 1, 0], [0, 0, 1 / J], [0, 0, -1 / tau]])
    B = np.array([[0], [0], [1 / tau]])
    M = expm(np.block([[A, B], [np.zeros((1, 4))]]) / rate)
    Ad, Bd = M[:3, :3], M[:3, 3:]
    z = np.linalg.eigvals(Ad - Bd @ np.array([[kp, kd, 0.0]]))
    s = np.log(z.astype(complex)) * rate
    return float(min(-x.real / abs(x) for x in s if x.imag > 1e-6))


def closed_loop_damping(tau: float) -> float:
    """Damping ratio of the roll rate after a 0.15 rad roll step in hover (no noise)."""
    p = ControllerParams()
    p = p.replace(airframe=dataclasses.replace(p.airframe, tau_motor=tau))
    s = paper_test_1()
    keys = (JoystickKey(t=STEP_T), JoystickKey(t=STEP_T + 0.005, roll=0.15))
    quiet = dataclasses.replace(
        s.sensors, acc_noise=0.0, gyro_noise=0.0, gyro_bias=0.0, altimeter_noise=0.0
    )
    s = s.replace(pilot=dataclasses.replace(s.pilot, joystick=keys), sensors=quiet)
    r = simulate(s, p, seed=0)
    t = r.trace.time
    m = (t >= STEP_T) & (t <= STEP_T + 2.0)
    w, tt = r["w_x"][m], t[m]
    zc = np.flatnonzero(np.diff(np.sign(w)) != 0)
    peaks = [a + int(np.argmax(np.abs(w[a : b + 1]))) for a, b in itertools.pairwise(zc)]
    sigma = -np.polyfit(tt[peaks], np.log(np.abs(w[peaks])), 1)[0]
    f = (len(zc) - 1) / 2 / (tt[zc[-1]] - tt[zc[0]])
    return float(sigma / math.hypot(sigma, 2 * math.pi * f))


@pytest.mark.parametrize("tau", [0.03, 0.015])
def test_closed_loop_damping_matches_the_linearised_loop(tau: float) -> None:
    p = ControllerParams()
    lin = linear_damping(tau, p.actuator_scaling.torque[0], p.airframe.inertia[0], p.gains)
    sim = closed_loop_damping(tau)
    print(f"\ntau_motor {tau}: linearised zeta {lin:.3f}, closed loop {sim:.3f}")
    assert sim == pytest.approx(lin, abs=0.02)


def test_li_motors_ring_and_the_calibrated_preset_does_not() -> None:
    g = Gains()
    k_ratio = (g.K_d1[0] + (2 / math.pi) * g.K_d2[0]) / ((2 / math.pi) * g.K_p[0])
    assert k_ratio == pytest.approx(0.0384, abs=1e-4)  # Routh: stable only for tau < 38 ms
    assert closed_loop_damping(0.03) < 0.03  # Li 2014's motor: the ringing of issue 10
    assert ControllerParams().airframe.tau_motor == 0.015
    assert closed_loop_damping(0.015) > 0.15
