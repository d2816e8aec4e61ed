"""The compiled closed loop: one vehicle vs a batch, outcomes, divergence, seeding from a log."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from controller import ControllerParams
from flightlog.importers import open_log
from flightlog.run.seeded import simulate_log
from plant.builtin import failed_low_release, paper_test_1
from plant.scenario import Scenario
from sim import outcome as O
from sim import outcomes, simulate, simulate_batch

REPO = Path(__file__).resolve().parents[2]
ROBUST = ControllerParams(variant="robust")


def _short(s: Scenario, **hand: object) -> Scenario:
    """A throw on a compressed timeline (tests stay fast)."""
    h = dataclasses.replace(s.hand, t_grab=0.2, t_lift=1.0, t_push=1.3, **hand)
    p = dataclasses.replace(s.pilot, t_land=100.0)
    return s.replace(hand=h, pilot=p, duration=4.0)


def test_batch_equals_single_vehicle_runs() -> None:
    """The batch's outcome rows are the single runs' outcomes, bit for bit."""
    base = _short(paper_test_1())
    scs = [
        _short(paper_test_1(), spin=(0.0, 0.0, w), release_height=h)
        for w, h in ((9.0, 1.6), (3.0, 1.2), (6.0, 2.0), (0.0, 1.5))
    ]
    air = [
        dataclasses.replace(ROBUST.airframe, mass=ROBUST.airframe.mass * s)
        for s in (1, 1.1, 0.9, 1)
    ]
    table = simulate_batch(scs, ROBUST, seed=11, plant_airframes=air)
    for i, (s, a) in enumerate(zip(scs, air, strict=True)):
        single = simulate_batch(s, ROBUST, seed=11, indices=[i], plant_airframes=a)[0]
        np.testing.assert_allclose(table[i], single, rtol=0, atol=1e-12, equal_nan=True)
    # and the recording single-vehicle run computes the same outcome
    rec = simulate(scs[0], ROBUST, seed=0)
    row = simulate_batch(scs[0], ROBUST, seed=0)[0]
    np.testing.assert_allclose(
        O.Outcome.from_vector(row).max_rate, rec.outcome.max_rate, rtol=0, atol=1e-12
    )
    assert O.Outcome.from_vector(row) == rec.outcome
    assert base.duration == 4.0


def test_outcome_does_not_depend_on_batch_composition() -> None:
    scs = [_short(paper_test_1(), spin=(0.0, 0.0, float(w))) for w in range(6)]
    full = simulate_batch(scs, ROBUST, seed=3)
    rev = simulate_batch(scs[::-1], ROBUST, seed=3, indices=list(range(6))[::-1])
    np.testing.assert_array_equal(full, rev[::-1])
    part = simulate_batch(scs[2:4], ROBUST, seed=3, indices=[2, 3])
    np.testing.assert_array_equal(full[2:4], part)


def test_noise_depends_on_the_seed() -> None:
    s = _short(paper_test_1())
    a = simulate(s, ROBUST, seed=1)
    b = simulate(s, ROBUST, seed=2)
    assert not np.array_equal(a.trace.data, b.trace.data)
    np.testing.assert_array_equal(a.trace.data, simulate(s, ROBUST, seed=1).trace.data)


def test_failed_throw_crashes_with_its_impact_speed() -> None:
    r = simulate(failed_low_release(), ROBUST)
    o = r.outcome
    assert o.crashed and not o.recovered and not o.diverged
    assert o.impact_speed is not None and o.impact_speed > 2.0
    assert o.t_contact is not None and o.t_contact < o.t_release + 0.5
    assert o.t_thrust is not None and o.t_thrust > o.t_contact  # the ESCs started too late
    assert o.min_height == pytest.approx(0.0, abs=0.01)


def test_spin_beyond_the_gyro_range_is_a_divergence_outcome() -> None:
    s = _short(paper_test_1(), spin=(0.0, 0.0, 40.0))  # > 2000 deg/s = 34.9 rad/s
    o = outcomes(simulate_batch(s, ROBUST))[0]
    assert o.diverged
    assert "gyro" in o.reason
    assert o.t_end < s.duration
    r = simulate(s, ROBUST)  # recording: the Trace stops where it diverged
    assert r.outcome.diverged and r.trace.time[-1] == pytest.approx(r.outcome.t_end)


def test_nan_state_is_a_divergence_outcome() -> None:
    air = dataclasses.replace(ROBUST.airframe, drag=(float("nan"), 0.0, 0.0))
    o = outcomes(simulate_batch(_short(paper_test_1()), ROBUST, plant_airframes=air))[0]
    assert o.diverged and "NaN" in o.reason


def test_recovery_outcome_fields_are_consistent() -> None:
    r = simulate(_short(paper_test_1()), ROBUST)
    o = r.outcome
    assert o.recovered and o.time_to_recovery is not None
    assert r.trace.events.t_recovered == pytest.approx(o.t_release + o.time_to_recovery)
    z = r["z"][r.trace.time >= o.t_release]
    assert o.min_height == pytest.approx(z.min())
    assert o.z_release is not None and o.altitude_lost is not None
    assert o.altitude_lost <= o.z_release - o.min_height + 1e-12


def test_seeded_from_a_recorded_throw() -> None:
    """The hand phase is the log's samples; the plant flies from its release on."""
    log = open_log(REPO / "sample_logs" / "synthetic-throw.csv")
    # the CSV has no altitude (the plant starts at 1.5 m) and its hand lets go soon after the
    # launch: the ardrone2's 1.0 s ESC start-up would meet the ground first, so the plant's
    # ESCs are quicker here (this test is about the seeding, not about the ESCs)
    quick = dataclasses.replace(ROBUST.airframe, esc_startup=0.5)
    r = simulate_log(log, ROBUST, flight_time=3.0, plant_airframe=quick)
    t_rel = r.trace.metadata["t_release_from_log"]
    before = r.trace.time < t_rel
    imu = log["imu"]
    # before the release the controller was fed the log's IMU (200 Hz clock on a 1 kHz log)
    k = int(np.flatnonzero(before)[-1])
    i = int(np.searchsorted(imu["t"].to_numpy(), r.trace.time[k], side="right") - 1)
    assert r.trace["gyro_z"][k] == pytest.approx(imu["gyro_z"].iloc[i])
    assert r.outcome.t_release == pytest.approx(t_rel)
    assert r.outcome.recovered


def test_plant_imports_neither_flightlog_nor_cli() -> None:
    for path in (REPO / "plant").glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            for n in names:
                assert not n.startswith(("flightlog", "cli")), f"{path.name} imports {n}"


def test_release_found_in_the_real_ardrone_bag(real_logs: Path) -> None:
    """The AR.Drone recording's free fall (about t = 21.4 s, SOURCES.md) is the release."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the importer's notes about this old bag
        log = open_log(real_logs / "ardrone_imu.bag")
    r = simulate_log(log, ROBUST, flight_time=1.0)
    assert r.trace.metadata["t_release_from_log"] == pytest.approx(21.4, abs=0.2)
    assert r.outcome.t_release == pytest.approx(r.trace.metadata["t_release_from_log"])
    assert r.trace.time[-1] == pytest.approx(r.outcome.t_release + 1.0, abs=0.01)
