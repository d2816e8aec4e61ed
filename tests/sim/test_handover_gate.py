"""The default's handover gate (issue 20): it hands over on every throw the ungated equations
recover in flight, and never in the hand after a knock.

Held-out-style cases of our own, drawn here and nowhere else (not the sweep files' seeds):
tumbling throws whose ESCs give thrust in the push or just after the release (the free fall
fragments under the rotors' minimum thrust), throws whose motors already run in the hand (a
knock latched gamma_mu first), and knocks while the vehicle is held.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from controller import ControllerParams, DeploymentController
from controller.params import Airframe
from plant.builtin import paper_test_1
from plant.scenario import Scenario
from sim.runner import outcomes, simulate_batch

UNGATED = ControllerParams(variant="paper-errata")
DEFAULT = ControllerParams()


def _throws(
    n: int, seed: int, knock: bool, level: bool = False
) -> tuple[list[Scenario], list[Airframe]]:
    rng = np.random.default_rng(seed)
    base = paper_test_1()
    scs, airs = [], []
    for _ in range(n):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if level:  # held within 30 deg of level: the handover conditions hold in the hand
            tilt, axis = np.radians(rng.uniform(0.0, 30.0)), rng.normal(size=2)
            axis /= np.linalg.norm(axis)
            q = np.array([np.cos(tilt / 2), *(np.sin(tilt / 2) * axis), 0.0])
        hand = dataclasses.replace(
            base.hand,
            t_grab=2.0,
            hold_attitude=tuple(float(c) for c in q),  # any attitude: tumbling releases
            spin=tuple(float(c) for c in rng.uniform(-6.0, 6.0, 3)),
            spin_time=0.3,
            push_duration=0.3,
            push_acc=float(rng.uniform(20.0, 45.0)),
            push_direction=(float(rng.uniform(0.0, 0.5)), 0.0, 1.0),
            release_height=float(rng.uniform(2.0, 4.0)),
        )
        if knock:
            held = hand.t_grab + hand.t_lift
            hand = dataclasses.replace(
                hand,
                jolt_time=float(rng.uniform(held, hand.t_push - 0.4)),
                jolt_acc=float(rng.uniform(15.0, 40.0)),
            )
        scs.append(base.replace(hand=hand, duration=11.0))
        airs.append(
            dataclasses.replace(
                Airframe(),
                esc_startup=float(rng.uniform(0.1, 0.3))
                if not knock
                else float(rng.uniform(0.1, 1.0)),
                tau_motor=float(rng.uniform(0.015, 0.03)),
            )
        )
    return scs, airs


def _fly(scs: list[Scenario], airs: list[Airframe], params: ControllerParams) -> list:  # type: ignore[type-arg]
    ps = [params.replace(airframe=a) for a in airs]
    return outcomes(simulate_batch(scs, ps, seed=5, plant_airframes=airs))


def _in_flight(o: object) -> bool:
    return bool(
        o.recovered and not o.crashed  # type: ignore[attr-defined]
        and o.t_handover is not None and o.t_handover > o.t_release  # type: ignore[attr-defined]
    )  # fmt: skip


@pytest.mark.parametrize("knock", [False, True], ids=["fast-escs", "motors-on-in-the-hand"])
def test_the_default_hands_over_on_every_throw_the_ungated_equations_recover(knock: bool) -> None:
    scs, airs = _throws(40, 2020 + knock, knock)
    ungated, default = _fly(scs, airs, UNGATED), _fly(scs, airs, DEFAULT)
    ok = [i for i, o in enumerate(ungated) if _in_flight(o)]
    assert len(ok) >= 20  # the cases are real recoveries ...
    if not knock:
        # ... and the free fall is fragmented on some: the first dip of gamma_a under 0.5 is
        # shorter than MIN_FREE_FALL (the contiguous free fall the old gate waited for)
        short = [i for i in ok if default[i].free_fall is None
                 or default[i].free_fall[1] - default[i].free_fall[0] < 0.1]  # fmt: skip
        assert len(short) >= 3
    missed = [i for i in ok if not _in_flight(default[i])]
    assert missed == []
    # and never in the hand
    assert all(o.t_handover is None or o.t_handover > o.t_release for o in default)


def test_the_default_never_hands_over_in_the_hand_after_a_knock() -> None:
    scs, airs = _throws(30, 77, knock=True, level=True)
    ungated, default = _fly(scs, airs, UNGATED), _fly(scs, airs, DEFAULT)

    def in_hand(o: object) -> bool:
        return o.t_handover is not None and o.t_handover < o.t_release  # type: ignore[attr-defined]

    assert sum(in_hand(o) for o in ungated) >= 20  # the knocks latch gamma_mu in the hand
    assert not any(in_hand(o) for o in default)


def _gamma_R_after(samples: list[tuple[float, float]]) -> float:
    """Open loop: launch (3 g for 0.2 s), then ``(specific force, seconds)`` pieces, then 0.5 s
    held level and still at 1 g; gamma_R at the end."""
    ctl = DeploymentController(DEFAULT)
    t, dt, q = 0.0, 0.005, (1.0, 0.0, 0.0, 0.0)
    out: dict[str, float] = {}
    for acc, dur in [(9.81, 1.0), (30.0, 0.2), *samples, (9.81, 0.5)]:
        for _ in range(round(dur / dt)):
            out = ctl.step(t, (0.0, 0.0, acc), (0.0, 0.0, 0.0), q, z=1.5, z_dot=0.0)
            t += dt
    return float(out["gamma_R"])


def test_the_gate_counts_free_fall_and_minimum_thrust_not_a_hands_lowering() -> None:
    assert _gamma_R_after([]) == 0.0  # knocked and held: closed
    assert _gamma_R_after([(0.3, 0.1)]) > 0.9  # 0.1 s of free fall: open, as before
    assert _gamma_R_after([(0.3, 0.08)]) == 0.0  # a shorter dip: closed, as before
    # under the rotors' minimum thrust (0.45-0.7 g, gamma_a flickering about 0.5): open
    flicker = [(4.4, 0.02), (5.6, 0.03)] * 8  # 0.4 s, 0.16 s of it below g/2
    assert _gamma_R_after(flicker) > 0.9
    # a hand lowering the vehicle (0.6 g for 0.25 s, then 1.4 g as it stops), three times
    lowering = [(5.9, 0.25), (13.7, 0.25), (9.81, 0.3)] * 3
    assert _gamma_R_after(lowering) == 0.0
