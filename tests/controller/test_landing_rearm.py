"""After the landing reset the touchdown does not spin the motors; a new launch still does.

Open loop through ``DeploymentController.step``: a push (|a| > alpha_mu = 2 g), a free
fall, hover, the pilot lands (z_usr = 0), the reset, then the touchdown spike.  The
expected gamma_mu is (46) evaluated here by hand: tanh(zeta_mu * integral of
(tanh(beta_mu (|a| - alpha_mu)) + 1) dt).
"""

from __future__ import annotations

import math

import numpy as np

from controller import ControllerParams, DeploymentController

G = 9.81
DT = 0.005


def _fly_and_land(ctl: DeploymentController) -> float:
    """Push, free fall, hover high, then land; returns the time of the landing reset."""
    t = 0.0
    level = (1.0, 0.0, 0.0, 0.0)
    phases = [
        (1.0, (0, 0, G), 2.0, 0.0, 0.5),  # on the ground
        (0.4, (0, 0, 3 * G), 2.0, 0.0, 0.5),  # the push
        (0.5, (0, 0, 0.0), 2.0, -3.0, 0.5),  # free fall
        (3.0, (0, 0, G), 1.0, 0.0, 0.5),  # hover: gamma_R rises, t_z0 latches
    ]
    for dur, acc, z, zd, z_usr in phases:
        for _ in range(round(dur / DT)):
            t += DT
            ctl.step(t, acc, (0, 0, 0), level, z=z, z_dot=zd, z_usr=z_usr)
    while ctl.resets == 0 and t < 10.0:  # landed, the pilot asks for the ground: the reset
        t += DT
        ctl.step(t, (0, 0, G), (0, 0, 0), level, z=0.05, z_dot=0.0, z_usr=0.0)
    return t


def test_the_touchdown_spike_after_the_reset_leaves_the_motors_off() -> None:
    ctl = DeploymentController(ControllerParams())
    t = _fly_and_land(ctl)
    assert ctl.resets == 1  # landed long enough: every integral cleared (section VI)
    level = (1.0, 0.0, 0.0, 0.0)
    outs = []
    for k in range(200):  # 1 s on the ground, a 3 g touchdown spike 50 ms after the reset
        t += DT
        a = (0, 0, 3 * G) if k in (10, 11) else (0, 0, G)
        outs.append(ctl.step(t, a, (0, 0, 0), level, z=0.05, z_dot=0.0, z_usr=0.0))
    # (46) as printed would integrate the spike: 2 samples of ~2 -> gamma_mu = tanh(10 * 0.02)
    as_printed = math.tanh(10.0 * 2 * DT * (math.tanh(10.0 * (3 * G - 2 * G)) + 1.0))
    assert as_printed > 0.19
    assert max(o["gamma_mu"] for o in outs) == 0.0
    assert max(float(np.max(o.omega)) for o in outs) == 0.0


def test_a_new_launch_after_the_landing_starts_the_motors() -> None:
    ctl = DeploymentController(ControllerParams())
    t = _fly_and_land(ctl)
    level = (1.0, 0.0, 0.0, 0.0)
    for _ in range(round(1.0 / DT)):  # at rest on the ground: (46) re-arms after t_land
        t += DT
        ctl.step(t, (0, 0, G), (0, 0, 0), level, z=0.05, z_dot=0.0, z_usr=0.0)
    for _ in range(round(0.4 / DT)):  # a second push
        t += DT
        out = ctl.step(t, (0, 0, 3 * G), (0, 0, 0), level, z=1.0, z_dot=0.0, z_usr=0.5)
    expected = math.tanh(10.0 * 0.4 * (math.tanh(10.0 * G) + 1.0))  # (46) over the push
    assert abs(out["gamma_mu"] - expected) < 0.01
    assert float(np.min(out.omega)) > 0.0
