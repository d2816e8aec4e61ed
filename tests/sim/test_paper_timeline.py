"""The paper's two experiments (section VII), reproduced by the default controller.

Every expected value below is the paper's (section VII and the captions of
Figs. 5-23), with the tolerances of issue 10; the measurements are made here,
independently of the toolkit's own event detection and report code: Euler
angles by scipy, switch crossings and quaternion comparisons with numpy on the
Trace, ground contact on the plant's true height.  Run ``pytest -s`` to print
the measured numbers.

A separate test documents the literal ``paper`` ablation's failure (q_d = -q_r
after a yaw spin past pi); no test requires any variant to crash the paper's
throws.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controller import ControllerParams
from controller.params import ActuatorScaling
from plant.builtin import paper_test_1, paper_test_2
from plant.scenario import Scenario
from sim import SimResult, simulate, simulate_batch
from sim.runner import outcomes

_cache: dict[str, SimResult] = {}


def run(name: str) -> SimResult:
    if name not in _cache:
        scenario = {"paper-test-1": paper_test_1, "paper-test-2": paper_test_2}[name]()
        _cache[name] = simulate(scenario, ControllerParams(), seed=0)  # the default variant
    return _cache[name]


def first(t: np.ndarray, mask: np.ndarray) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if len(idx) else None


def euler_deg(q: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) [deg], ZYX, of scalar-first quaternions, by scipy."""
    ypr = Rotation.from_quat(q, scalar_first=True).as_euler("ZYX", degrees=True)
    return ypr[:, ::-1]


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between two quaternion series [deg], by scipy."""
    ra = Rotation.from_quat(a, scalar_first=True)
    rb = Rotation.from_quat(b, scalar_first=True)
    return np.degrees((ra.inv() * rb).magnitude())


def story(r: SimResult) -> dict[str, Any]:
    """The quantities section VII talks about, measured on one run."""
    tr = r.trace
    t = tr.time
    g_mu, g_a, g_r = tr["gamma_mu"], tr["gamma_a"], tr["gamma_R"]
    n: dict[str, Any] = {"t_launch": first(t, g_mu >= 0.5)}
    after = t >= n["t_launch"]
    k = int(np.flatnonzero(after & (g_a < 0.5))[0])
    n["ff"] = (float(t[k]), first(t[k:], g_a[k:] >= 0.5))
    n["t_recovered"] = first(t, after & (g_r >= 0.5))
    n["t_blend_done"] = first(t, after & (g_r >= 0.95))
    n["t_reset"] = first(t, (t > n["t_recovered"]) & (g_mu == 0.0))
    z = r["z"]
    n["t_contact"] = first(t, (t > n["ff"][0]) & (z < 0.02))
    q = tr.quaternion("q")
    n["q"], n["t"] = q, t
    flight = after & (t <= n["t_recovered"])
    n["flight"] = flight
    e = euler_deg(q)
    n["euler"] = e
    n["yaw_turns"] = float(np.ptp(np.unwrap(np.radians(e[flight, 2]))) / (2 * math.pi))
    roll_high = np.abs(e[flight, 0]) > 140.0
    n["roll140_episodes"] = int(np.sum(roll_high[1:] & ~roll_high[:-1]) + roll_high[0])
    n["max_pitch"] = float(np.abs(e[flight, 1]).max())
    body_z = Rotation.from_quat(q, scalar_first=True).apply([0.0, 0.0, 1.0])
    n["min_body_z_up"] = float(body_z[flight, 2].min())
    # in the air only: from the release to the handover, on the plant's true attitude
    t_rel = r.scenario.hand.t_release
    air = (t >= t_rel) & (t <= n["t_recovered"])
    q_true = np.stack([r[c] for c in ("q_w", "q_x", "q_y", "q_z")], axis=1)
    rot = Rotation.from_quat(q_true[air], scalar_first=True)
    tilt = np.degrees(np.arccos(np.clip(rot.apply([0.0, 0.0, 1.0])[:, 2], -1.0, 1.0)))
    n["air_max_tilt"] = float(tilt.max())
    high = tilt > 135.0
    n["air_episodes_135"] = int(np.sum(high[1:] & ~high[:-1]) + high[0])
    n["air_inverted_s"] = float(np.sum(tilt > 90.0) * np.median(np.diff(t)))
    steps = (rot[1:] * rot[:-1].inv()).as_rotvec()  # world-frame increments
    n["air_turns"] = float(steps[:, 2].sum() / (2 * math.pi))
    return n


def printable(n: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in n.items() if not isinstance(v, np.ndarray)}


# -- VII.A: first launching test, single axis rotation -----------------------------------------


def test_paper_test_1_timeline_of_fig_6() -> None:
    """Launch ~7 s, free fall 7.3-8.1 s, gamma_R >= 0.5 at ~8.5 s (VII.A text, Fig. 6)."""
    n = story(run("paper-test-1"))
    print("\npaper-test-1:", printable(n))
    assert n["t_launch"] == pytest.approx(7.0, abs=0.15)  # "launch it at t ~ 7s"
    ff0, ff1 = n["ff"]
    assert ff0 == pytest.approx(7.3, abs=0.15)  # "7.3s < t < 8.1s free-fall ... gamma_a"
    assert ff1 == pytest.approx(8.1, abs=0.15)
    assert n["t_recovered"] == pytest.approx(8.5, abs=0.3)  # "At t ~ 8.5s ... detected by gamma_R"
    # one free fall: gamma_a stays up from its end until the landing (no dips in hover)
    tr = run("paper-test-1").trace
    t = tr.time
    hover = (t > ff1) & (t < 16.0)
    assert tr["gamma_a"][hover].min() >= 0.5


def test_paper_test_1_references_q_r_then_q_j() -> None:
    """q_d is q_r before the handover, then q_j, switching smoothly, done before ~9 s (Fig. 9);
    q_j changes sign around 8 s (text on Fig. 8)."""
    r = run("paper-test-1")
    n = story(r)
    tr = r.trace
    t = tr.time
    q_r, q_j, q_d = (tr.quaternion(k) for k in ("q_r", "q_j", "q_d"))
    g_r = tr["gamma_R"]
    before = (t >= n["t_launch"]) & (g_r < 0.01)
    on_j = (g_r > 0.99) & (t < 14.0)
    assert angle_deg(q_d[before], q_r[before]).max() < 2.0
    assert angle_deg(q_d[on_j], q_j[on_j]).max() < 2.0
    assert n["t_blend_done"] <= 9.0 + 0.3
    blend = (g_r > 0.01) & (g_r < 0.99)
    assert blend.any()
    steps = angle_deg(q_d[:-1], q_d[1:])[blend[1:]]  # per 5 ms tick during the switch
    assert steps.max() < 3.0
    flips = t[1:][np.diff(np.sign(q_j[:, 0])) != 0]
    assert np.min(np.abs(flips - 8.0)) <= 0.3


def test_paper_test_1_two_yaw_turns_and_x_y_excursions() -> None:
    """Two complete rotations (Figs. 10, 13: q_0 changes sign twice; Fig. 14: two yaw
    discontinuities); launched far from the reference in x and y (Figs. 11-13)."""
    n = story(run("paper-test-1"))
    q, t = n["q"], n["t"]
    upto = t <= n["t_blend_done"]
    assert int(np.sum(np.diff(np.sign(q[upto, 0])) != 0)) == 2
    yaw = n["euler"][:, 2]
    assert int(np.sum(np.abs(np.diff(yaw[upto])) > 180.0)) == 2
    settled = np.unwrap(np.radians(yaw))[(t > 12.0) & (t < 14.0)]
    assert np.degrees(settled).mean() == pytest.approx(720.0, abs=10.0)  # two turns, then q_usr
    flight = n["flight"]
    assert np.abs(q[flight, 1]).max() >= 0.1 and np.abs(q[flight, 2]).max() >= 0.1


def test_paper_test_1_altitude_ramp_landing_and_reset() -> None:
    """z_d ramps down to z_usr = 0.5 m after the recovery; landed and reset at ~17 s with no
    ground contact before (text on Figs. 6 and 15)."""
    r = run("paper-test-1")
    n = story(r)
    tr = r.trace
    t = tr.time
    ramp = (t >= n["t_recovered"]) & (t < r.scenario.pilot.t_land)
    z_d = tr["z_d"][ramp]
    assert np.all(np.diff(z_d) <= 1e-12)  # a ramp down, never up
    assert z_d[0] >= 0.5 + 0.4 and z_d[-1] == pytest.approx(0.5)  # from above, to z_usr
    hover = (t > r.scenario.pilot.t_land - 2.0) & (t < r.scenario.pilot.t_land)
    assert np.abs(r["z"][hover] - 0.5).max() < 0.1  # the vehicle itself holds 0.5 m
    assert n["t_contact"] == pytest.approx(17.0, abs=0.5)  # the landing is the first contact
    assert n["t_reset"] == pytest.approx(17.0, abs=0.5)
    o = r.outcome
    assert not o.crashed and o.landed and o.resets == 1


# -- VII.B: second launching test, multiple axis rotation --------------------------------------


def test_paper_test_2_tumble_of_figs_16_to_23_happens_in_the_air() -> None:
    """Tipped past 135 deg twice (Fig. 21: roll "almost 150 deg in multiple occasions"),
    propellers pointing down (VII.B text), turning about the vertical (Figs. 20, 23), all
    measured from the release to the handover on the plant's true attitude (scipy), so the
    scripted hand contributes nothing."""
    n = story(run("paper-test-2"))
    print("\npaper-test-2:", printable(n))
    assert n["air_max_tilt"] > 135.0
    assert n["air_episodes_135"] >= 2
    assert n["air_inverted_s"] > 0.1  # the thrust axis below the horizon: propellers down
    assert abs(n["air_turns"]) >= 1.8  # two turns (the paper: three; see plant.builtin)


def test_paper_test_2_recovered_without_ground_contact() -> None:
    """Tossing, free fall and recovery detected in order (Fig. 16 a-c); recovered before
    touching the ground ("at the end, the proposed algorithm successfully recovers")."""
    r = run("paper-test-2")
    n = story(r)
    ff0, ff1 = n["ff"]
    assert n["t_launch"] < ff0 < ff1 < n["t_recovered"]
    assert n["t_contact"] > r.scenario.pilot.t_land  # the first contact is the landing
    assert not r.outcome.crashed and r.outcome.recovered


# -- not a knife edge -----------------------------------------------------------------------------


def _perturbed(base: Scenario) -> list[tuple[str, Scenario, ControllerParams]]:
    p = ControllerParams()
    h = base.hand
    out = [("as built", base, p)]
    for f in (0.95, 1.05):
        spin = tuple(c * f for c in h.spin)
        out.append((f"spin x{f}", base.replace(hand=dataclasses.replace(h, spin=spin)), p))
    for dz in (-0.1, 0.1):
        hand = dataclasses.replace(h, release_height=h.release_height + dz)
        out.append((f"height {dz:+}", base.replace(hand=hand), p))
    for de in (-0.05, 0.05):
        air = dataclasses.replace(p.airframe, esc_startup=p.airframe.esc_startup + de)
        out.append((f"ESC {de:+}", base, p.replace(airframe=air)))
    for dl in (-0.0025, 0.0025):
        air = dataclasses.replace(p.airframe, tau_motor=p.airframe.tau_motor + dl)
        out.append((f"rotor lag {dl:+}", base, p.replace(airframe=air)))
    for f in (0.8, 1.2):
        out.append((f"torque x{f}", base, p.replace(scaling=_torque(p, f))))
    return out


def _torque(p: ControllerParams, f: float) -> ActuatorScaling:
    s = p.actuator_scaling
    return ActuatorScaling("scaled", tuple(c * f for c in s.torque), s.thrust)  # type: ignore[arg-type]


@pytest.mark.parametrize("name", ["paper-test-1", "paper-test-2"])
def test_reproduction_survives_small_perturbations(name: str) -> None:
    """Spin +-5 %, release height +-0.1 m, ESC start-up +-0.05 s, rotor lag +-2.5 ms, torque
    scaling +-20 %: both tests are still recovered without a crash, test 1 keeps Fig. 6's
    free fall (closed-loop throws are sensitive, SPEC section 2: the scenarios are not on a
    knife edge of the calibrated hardware)."""
    base = paper_test_1() if name == "paper-test-1" else paper_test_2()
    cases = _perturbed(base)
    res = outcomes(simulate_batch([s for _, s, _ in cases], [p for _, _, p in cases], seed=0))
    spread = {
        label: (o.free_fall, o.t_handover, o.crashed)
        for (label, _, _), o in zip(cases, res, strict=True)
    }
    print(f"\n{name}:", spread)
    for o in res:
        assert o.recovered and not o.crashed
        if name == "paper-test-1":
            assert o.free_fall[0] == pytest.approx(7.3, abs=0.15)
            assert o.free_fall[1] == pytest.approx(8.1, abs=0.15)


def _with_lag(tau: float) -> ControllerParams:
    p = ControllerParams()
    return p.replace(airframe=dataclasses.replace(p.airframe, tau_motor=tau))


def test_where_the_published_motor_lag_leaves_the_paper_tests() -> None:
    """The sensitivity docs/reference/readings.md and the reports state, on the rotor lag.

    Routh-Hurwitz on the linearised roll loop (``tests/sim/test_attitude_damping.py``):
    with Table I it is unstable for tau > k_d / k_p = 38.4 ms, whatever the actuator
    scaling, so neither test can recover at 40 ms.  At the published 30 ms (Li 2014;
    paparazzi's AR.Drone 2 INDI airframe) the loop rings (damping ratio ~0.01): test 1 is
    recovered, but 2 s or more after its free fall instead of the paper's 0.4 s, and test 2's
    tumble is lost.  The calibrated 15 ms recovers both.
    """
    g = ControllerParams().gains
    bound = (g.K_d1[0] + (2 / math.pi) * g.K_d2[0]) / ((2 / math.pi) * g.K_p[0])
    lags = (0.015, 0.03, bound + 0.0016)
    scen = [paper_test_1(), paper_test_2()]
    cases = [(s, _with_lag(tau)) for tau in lags for s in scen]
    res = outcomes(simulate_batch([s for s, _ in cases], [p for _, p in cases], seed=0))
    got = {(tau, s.name): o for (s, p), o in zip(cases, res, strict=True)
           for tau in [p.airframe.tau_motor]}  # fmt: skip
    for name in ("paper-test-1", "paper-test-2"):
        assert got[(0.015, name)].recovered and not got[(0.015, name)].crashed
        assert not got[(lags[2], name)].recovered or got[(lags[2], name)].crashed
    t1 = got[(0.03, "paper-test-1")]
    assert t1.recovered and t1.t_handover is not None and t1.free_fall[1] is not None
    assert t1.t_handover - t1.free_fall[1] > 2.0
    assert got[(0.03, "paper-test-2")].crashed


@pytest.mark.parametrize("name", ["paper-test-1", "paper-test-2"])
def test_no_motor_command_after_the_landing_reset(name: str) -> None:
    """After "landed, every variable reset" the touchdown spike does not re-arm (46): the
    controller commands zero speed and the plant's rotors stop (SPEC section VI)."""
    r = run(name)
    tr = r.trace
    t = tr.time
    n = story(r)
    assert n["t_reset"] is not None
    after = t > n["t_reset"]
    omega = np.stack([tr[f"omega_{i}"] for i in range(1, 5)], axis=1)[after]
    assert np.all(omega == 0.0)
    rotors = np.stack([r[f"rotor_{i}"] for i in range(1, 5)], axis=1)
    assert np.all(rotors[t > n["t_reset"] + 0.5] < 1.0)  # spun down within the rotor lag


def test_landed_throws_of_a_small_sweep_keep_their_motors_off() -> None:
    """Variations of test 1 (spin, release height, landing time) that land: none commands a
    motor after its landing reset."""
    base = paper_test_1()
    h = base.hand
    landed = 0
    for k, (f, dz, t_land) in enumerate([(0.9, 0.0, 13.0), (1.1, 0.2, 14.0), (1.0, -0.2, 15.5)]):
        hand = dataclasses.replace(h, spin=tuple(c * f for c in h.spin),
                                   release_height=h.release_height + dz)  # fmt: skip
        s = base.replace(hand=hand, pilot=dataclasses.replace(base.pilot, t_land=t_land))
        r = simulate(s, ControllerParams(), seed=k)
        if not r.outcome.landed:
            continue
        landed += 1
        tr = r.trace
        t = tr.time
        reset = t[(t > t_land) & (tr["gamma_mu"] == 0.0)]
        assert len(reset)
        omega = np.stack([tr[f"omega_{i}"] for i in range(1, 5)], axis=1)
        assert np.all(omega[t >= reset[0]] == 0.0)
    assert landed == 3


# -- the literal paper, an ablation ---------------------------------------------------------


def test_literal_paper_ablation_flips_a_level_vehicle_after_a_yaw_spin_past_pi() -> None:
    """The documented failure of variant ``paper`` (controller.params.VARIANTS).

    A level throw spinning about yaw (no spin-up in the hand) has turned more than half a
    turn when the motors give thrust, so q has a negative scalar part; with the identity
    q_usr, (31) gives q_j = -1, ln(-1) = 0 by (3), and (32) returns q_d = -q_r: a full turn
    of "error" about an axis set by rounding flips the level vehicle.  The default, with
    the shortest-arc treatment, recovers the same throw.
    """
    base = paper_test_1()
    level = (1.0, 0.0, 0.0, 0.0)
    hand = dataclasses.replace(base.hand, hold_attitude=level, spin_time=0.0, spin=(0, 0, 5.0))
    scenario = base.replace(hand=hand)
    lit = simulate(scenario, ControllerParams(variant="paper"), seed=0)
    default = simulate(scenario, ControllerParams(), seed=0)
    tr = lit.trace
    g_a = tr["gamma_a"]
    ff = int(np.flatnonzero((tr.time > 7.0) & (g_a < 0.5))[0])
    k = ff + int(np.flatnonzero(g_a[ff:] >= 0.5)[0])  # the free fall ends: thrust
    q, q_r, q_d = (tr.quaternion(c)[k] for c in ("q", "q_r", "q_d"))
    assert q[0] < 0.0  # the spin took the attitude past pi
    # q_d = -q_r, up to the little gamma_R leaked in during the push (no gate here)
    print(f"\ngamma_R {tr['gamma_R'][k]:.3f}, q_d . q_r {np.dot(q_d, q_r):.3f}")
    assert np.dot(q_d, q_r) < -0.9
    err = np.linalg.norm([tr["err_x"][k], tr["err_y"][k], tr["err_z"][k]])
    assert err > 1.6 * math.pi  # nearly a full turn of "error"
    assert tr["cos_xy"][k] > 0.99  # while the vehicle itself is level
    assert lit.outcome.crashed and not lit.outcome.recovered
    d = default.trace
    assert np.linalg.norm([d["err_x"][k], d["err_y"][k], d["err_z"][k]]) < 0.3
    assert default.outcome.recovered and not default.outcome.crashed
