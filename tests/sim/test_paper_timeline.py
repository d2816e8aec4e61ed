"""The paper's timeline (section VII.A, Fig. 6) on ``paper-test-1``: Table I, ardrone2, fl-air.

Paper: grabbed at ~4 s, launched at ~7 s, motors activated by gamma_mu at the
launch, free fall 7.3-8.1 s, recovered (gamma_R) at ~8.5 s, handed to the pilot,
altitude ramping down to z_usr = 0.5 m, landed at ~17 s and reset.

Result with this plant (seed 0; ``python -m pytest -s`` prints the numbers):

* ``short-blend`` and ``robust`` meet every point: launch detected 7.12 s, first
  thrust 7.60 s, free fall 7.305-7.63 s, recovered 8.395 s (1.10 s after the
  release), z_d ramps from z_min = 1 m to 0.5 m, no ground contact until the
  pilot lands, one reset.  The free fall lasts 0.33 s, not the paper's 0.8 s:
  the ESCs start at the push (gamma_mu rises with |a| > 2 g) and give thrust
  0.5 s later (``esc_startup``), i.e. 0.3 s after the release.  The paper's
  0.8 s would need the thrust about 1.0 s after the launch detection.
* ``paper`` and ``gated-handover`` crash.  The yaw spin takes the attitude past
  pi, so q has a negative scalar part; (31) then gives ``q_j = -q_usr = -1`` for
  the identity ``q_usr``, whose ``ln`` is 0 by (3), so (32) gives
  ``q_d = q_r (x) (-1) = -q_r``: the error ``2 ln(q_d* (x) q)`` is a 2 pi rotation
  about an axis set by rounding, and when gamma_a rises (thrust) the attitude
  term drives the level vehicle over.  Any ``q_usr`` with a non-zero vector part
  (e.g. 0.1 rad of yaw) avoids it: the paper law then recovers this throw in
  1.09 s.  Yaw spins up to 4 rad/s (attitude angle < pi at thrust) work too.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from controller import ControllerParams
from plant.builtin import paper_test_1
from sim import SimResult, simulate

WORKING = ("short-blend", "robust")
FAILING = ("paper", "gated-handover")
_cache: dict[str, SimResult] = {}


def run(variant: str) -> SimResult:
    if variant not in _cache:
        _cache[variant] = simulate(paper_test_1(), ControllerParams(variant=variant), seed=0)
    return _cache[variant]


def timeline(r: SimResult) -> dict[str, Any]:
    """The numbers of Fig. 6's story for one run."""
    o = r.outcome
    tr = r.trace
    t = tr.time
    hand = r.scenario.hand
    ramp = (t > (o.t_handover or np.inf)) & (t < r.scenario.pilot.t_land)
    hover = (t > r.scenario.pilot.t_land - 2.0) & (t < r.scenario.pilot.t_land)
    return {
        "t_push": hand.t_push,
        "t_release": o.t_release,
        "t_launch": o.t_launch,
        "gamma_mu_before_push": float(tr["gamma_mu"][t < hand.t_push].max()),
        "t_thrust": o.t_thrust,
        "free_fall": o.free_fall,
        "free_fall_duration": o.free_fall_duration,
        "t_recovered": tr.events.t_recovered,
        "time_to_recovery": o.time_to_recovery,
        "t_handover": o.t_handover,
        "z_d_max_after_handover": float(tr["z_d"][ramp].max()) if ramp.any() else None,
        "z_d_end": float(tr["z_d"][hover].max()) if hover.any() else None,
        "z_true_hover": (float(r["z"][hover].min()), float(r["z"][hover].max()))
        if hover.any()
        else None,
        "t_contact": o.t_contact,
        "t_land": r.scenario.pilot.t_land,
        "crashed": o.crashed,
        "resets": o.resets,
    }


@pytest.mark.parametrize("variant", WORKING)
def test_paper_timeline(variant: str) -> None:
    r = run(variant)
    n = timeline(r)
    print(f"\n{variant}: {n}")
    o = r.outcome
    # motors start at the push, not before
    assert n["gamma_mu_before_push"] < 1e-6
    assert n["t_push"] < n["t_launch"] < n["t_release"]
    esc = r.airframe.esc_startup
    assert n["t_launch"] - 0.05 + esc <= n["t_thrust"] <= n["t_launch"] + esc
    # free fall detected right after release, ending once thrust builds
    ff0, ff1 = n["free_fall"]
    assert 0.0 <= ff0 - n["t_release"] <= 0.02
    assert n["t_thrust"] <= ff1 <= n["t_thrust"] + 0.1
    # attitude recovered within 1.5 s of release; the handover comes after the release
    assert o.recovered and n["time_to_recovery"] <= 1.5
    assert n["t_handover"] > n["t_release"]
    # altitude: the ramp starts at max(z, z_min, z_usr) = z_min and descends to z_usr = 0.5 m
    z_min = r.params.recovery.z_min
    assert n["z_d_max_after_handover"] == pytest.approx(z_min, abs=0.02)
    assert n["z_d_end"] == pytest.approx(0.5)
    lo, hi = n["z_true_hover"]
    assert lo > 0.4 and hi < 0.6
    # no ground contact before the pilot lands; then landed and reset (section VI)
    assert n["t_contact"] is not None and n["t_contact"] > n["t_land"]
    assert not n["crashed"] and o.landed and n["resets"] >= 1


@pytest.mark.parametrize("variant", FAILING)
def test_paper_law_as_written_tips_over_with_identity_q_usr(variant: str) -> None:
    """The documented failure: q_d = -q_r once q's scalar part is negative (module docstring)."""
    r = run(variant)
    print(f"\n{variant}: {timeline(r)}")
    tr = r.trace
    t = tr.time
    o = r.outcome
    ff_end = o.free_fall[1]
    assert ff_end is not None
    k = int(np.searchsorted(t, ff_end))  # gamma_a has just risen
    q = tr.quaternion("q")[k]
    q_r = tr.quaternion("q_r")[k]
    q_d = tr.quaternion("q_d")[k]
    assert q[0] < 0.0  # the yaw spin took the attitude past pi
    assert np.dot(q_d, q_r) == pytest.approx(-1.0, abs=1e-9)  # q_d = -q_r
    err = np.linalg.norm([tr["err_x"][k], tr["err_y"][k], tr["err_z"][k]])
    assert err == pytest.approx(2 * np.pi, abs=0.2)  # a full turn of "error"
    assert tr["cos_xy"][k] > 0.999  # while the vehicle itself is level (a pure yaw spin)
    assert o.crashed and not o.recovered
