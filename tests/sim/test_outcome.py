"""Outcome categories (one definition, exclusive) and the ground's side of a throw."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from controller import ControllerParams
from controller.params import G
from plant.builtin import failed_low_release
from sim import outcome as O
from sim import simulate


@pytest.mark.parametrize(
    ("recovered", "crashed", "diverged", "launched", "expected"),
    [
        (True, False, False, True, O.RECOVERED),
        (True, True, False, True, O.RECOVERED_CRASHED),
        (False, True, False, True, O.CRASHED),
        (False, False, False, True, O.NOT_RECOVERED),
        (False, True, False, False, O.NO_LAUNCH),  # crashed, but the motors never started
        (True, True, True, True, O.DIVERGED),  # divergence first, whatever else happened
        (False, False, True, False, O.DIVERGED),
    ],
)
def test_classify_follows_the_documented_order(
    recovered: bool, crashed: bool, diverged: bool, launched: bool, expected: str
) -> None:
    assert O.classify(recovered, crashed, diverged, launched) == expected


def test_every_combination_has_exactly_one_category_and_arrays_agree_with_scalars() -> None:
    combos = list(itertools.product([False, True], repeat=5))
    cols = [np.array(c) for c in zip(*combos, strict=True)]
    cats = O.classify(*cols)
    assert list(cats) == [O.classify(*c) for c in combos]
    assert set(cats) <= set(O.CATEGORIES)
    counts = {c: int(np.sum(cats == c)) for c in O.CATEGORIES}
    assert sum(counts.values()) == len(combos)  # exclusive: each combination counted once
    assert all(counts[c] > 0 for c in O.CATEGORIES)  # and every category reachable


@pytest.fixture(scope="module")
def ballistic_crash() -> object:
    """A throw that hits the ground with the motors still starting and no drag: ballistic."""
    sc = failed_low_release()
    sc = sc.replace(pilot=dataclasses.replace(sc.pilot, t_land=100.0))
    params = ControllerParams(variant="robust")
    plant = dataclasses.replace(params.airframe, drag=(0.0, 0.0, 0.0), esc_startup=20.0)
    return simulate(sc, params, seed=0, plant_airframe=plant)


def test_a_crash_is_what_the_plant_says_and_the_closed_form_impact_speed(
    ballistic_crash: object,
) -> None:
    r = ballistic_crash
    o = r.outcome  # type: ignore[attr-defined]
    assert o.crashed and not o.recovered and o.category == O.CRASHED
    # ballistic from the release: |v|^2 = |v_rel|^2 + 2 g z_rel (energy, no drag, no thrust)
    phase = r["phase"]  # type: ignore[index]
    k = int(np.flatnonzero(phase == 2)[0])
    v_rel = np.array([r["vx"][k], r["vy"][k], r["vz"][k]])  # type: ignore[index]
    expected = math.sqrt(float(v_rel @ v_rel) + 2 * G * float(r["z"][k]))  # type: ignore[index]
    assert o.impact_speed == pytest.approx(expected, abs=0.02)
    ev = r.trace.events  # type: ignore[attr-defined]
    assert ev.crashed and ev.ground.source == "plant"
    assert ev.ground.t_contact == o.t_contact and ev.ground.t_crash == o.t_contact
    assert ev.summary().splitlines()[0].startswith(f"CRASHED at {o.t_contact:.3f} s")


@pytest.mark.parametrize("every", [1, 8])  # every tick (200 Hz), and 25 Hz as in sample logs
def test_the_truth_stream_gives_the_same_contact_and_impact(
    ballistic_crash: object, every: int
) -> None:
    r = ballistic_crash
    o = r.outcome  # type: ignore[attr-defined]
    t = r.trace.time[::every]  # type: ignore[attr-defined]
    v = np.stack([r[c][::every] for c in ("vx", "vy", "vz")], axis=1)  # type: ignore[index]
    g = O.ground_from_phase(t, r["phase"][::every], r["z"][::every], v)  # type: ignore[index]
    assert g is not None and g.crashed and not g.landed
    # free fall: extrapolated from the last two samples, exact to the plant's 1 ms step
    assert g.t_contact == pytest.approx(o.t_contact, abs=0.002)
    assert g.impact_speed == pytest.approx(o.impact_speed, abs=0.02)
    assert g.t_crash == g.t_contact
    assert g.t_release == pytest.approx(o.t_release, abs=every * 0.005 + 1e-9)


def test_a_soft_touchdown_after_recovery_is_a_landing() -> None:
    t = np.arange(0.0, 6.0, 0.04)
    phase = np.where(t < 1.0, 1, np.where(t < 5.0, 2, 0)).astype(float)
    z = np.where(t < 5.0, 1.0, 0.0)
    v = np.zeros((len(t), 3))
    g = O.ground_from_phase(t, phase, z, v, t_recovered=2.0)
    assert g is not None and not g.crashed and g.landed
    assert g.t_landed == pytest.approx(5.0) and g.t_contact == pytest.approx(5.0)
    assert O.ground_from_phase(t, phase, z, v, t_recovered=None).landed is False  # type: ignore[union-attr]
    assert O.ground_from_phase(t, np.ones_like(t), z, v) is None  # never released
