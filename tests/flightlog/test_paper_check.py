"""The paper table's flight measures against scipy, its rows' kinds, and the actuation figure.

Tilt and turns about the vertical are computed by :mod:`flightlog.report.paper_check` with
numpy from the quaternions; here scipy's Rotation gives the same quantities independently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controller import ControllerParams
from flightlog.report import ReportContext, Run, Trajectory, paper_check
from flightlog.report.figures import actuation as fig_actuation
from flightlog.run.sensitivity import Trial, stops_recovering
from plant.builtin import paper_test_2
from sim import simulate


def test_tilt_matches_scipy_on_random_attitudes() -> None:
    rot = Rotation.random(500, random_state=3)
    q = rot.as_quat(scalar_first=True)
    z = rot.apply([0.0, 0.0, 1.0])[:, 2]
    expected = np.degrees(np.arccos(np.clip(z, -1.0, 1.0)))
    assert paper_check.tilt_deg(q) == pytest.approx(expected, abs=1e-9)


def test_turns_about_the_vertical_of_a_tumbling_spin() -> None:
    """A yaw spin of 2.4 turns with a roll wobble: scipy's world-frame increments agree, and
    a pure yaw spin counts exactly its turns."""
    t = np.linspace(0.0, 1.0, 801)
    yaw = 2.4 * 2 * math.pi * t
    roll = 1.2 * np.sin(9.0 * t)
    rot = Rotation.from_euler("ZYX", np.stack([yaw, 0.3 * roll, roll], axis=1))
    q = rot.as_quat(scalar_first=True)
    q[::7] *= -1.0  # the sign of a quaternion carries no rotation
    steps = (rot[1:] * rot[:-1].inv()).as_rotvec()
    assert paper_check.turns_about_vertical(q) == pytest.approx(steps[:, 2].sum() / (2 * math.pi))
    pure = Rotation.from_euler("z", yaw[:, None]).as_quat(scalar_first=True)
    assert paper_check.turns_about_vertical(pure) == pytest.approx(2.4, abs=1e-9)


def test_stops_recovering_finds_the_nearest_failures_either_side() -> None:
    def trial(v: float, ok: bool, nominal: bool = False) -> Trial:
        return Trial("rotor lag", v, "s", nominal, ok, not ok, 1.0 if ok else None)

    trials = [trial(0.005, False), trial(0.01, True), trial(0.015, True, True),
              trial(0.02, True), trial(0.03, False), trial(0.04, False)]  # fmt: skip
    assert stops_recovering(trials, "rotor lag") == (0.005, 0.03)
    assert stops_recovering(trials[1:4], "rotor lag") == (None, None)


@pytest.fixture(scope="module")
def test_2_run() -> Run:
    r = simulate(paper_test_2(), ControllerParams(), seed=0)
    return Run("paper-test-2", r.trace, Trajectory.from_truth(r.plant_frame()))


def test_rows_say_input_or_result_and_flight_rows_are_measured_after_release(
    test_2_run: Run,
) -> None:
    rows = paper_check.check(test_2_run.trace, test_2_run.trajectory)
    assert rows is not None
    kinds = {r.claim.quantity: r.claim.kind for r in rows}
    assert all(k == "result" or k.startswith("input") for k in kinds.values())
    m = paper_check.measure(test_2_run.trace, test_2_run.trajectory)
    traj = test_2_run.trajectory
    assert traj is not None
    air = (traj.t >= 7.3) & (traj.t <= m["t_recovered"])
    assert m["max_tilt"] == pytest.approx(paper_check.tilt_deg(traj.attitude[air]).max())
    assert m["max_tilt"] > 135.0  # in the air, whatever the hand did before the release
    assert m["turns_flight"] == pytest.approx(paper_check.turns_about_vertical(traj.attitude[air]))
    assert m["omega_after_reset"] == 0.0


def test_actuation_draws_commanded_and_actual_rotor_speed(test_2_run: Run) -> None:
    ctx = ReportContext((test_2_run,))
    fig = fig_actuation.actuation(ctx)
    texts = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert "ω_i commanded (47)" in texts and "ω_i actual rotor (ESC start-up, lag)" in texts
    actual = fig_actuation.actual_rotor(ctx, 0)
    assert actual is not None
    tr = test_2_run.trace
    t = tr.time
    start = (t > 7.1) & (t < 7.9)  # commanded, but the ESCs are still starting
    assert tr["omega_1"][start].max() > 100.0 and np.nanmax(actual[start]) == 0.0
    assert fig_actuation.saturated(tr, 2.0).any()


def test_the_paper_tables_contact_is_the_events_contact() -> None:
    # one computation of each number (issue 22): the table's "first ground contact" is the
    # contact the Events and the outcome give (the truth stream's phase), not a second
    # reading of the height; on paper-test-1 the height test said 17.08 s, the Events 17.138 s
    from pathlib import Path

    import flightlog

    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "paper-test-1.mcap"
    trace = flightlog.replay_log(sample).trace
    ground = trace.metadata["ground"]
    assert ground["source"] == "truth stream" and ground["landed"]
    m = paper_check.measure(trace)
    assert m["t_contact"] == ground["t_contact"] == trace.events.ground.t_contact
    assert m["t_contact"] == pytest.approx(17.138, abs=0.001)
