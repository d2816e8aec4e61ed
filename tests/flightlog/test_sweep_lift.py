"""A sweep's throw is launched by its push, not by the lift to the hold point."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from controller import ardrone2
from flightlog.sweep.spec import LIFT_ACC, throw_scenario
from plant.builtin import paper_test_1
from plant.hand import H_A, hand_series
from sim import outcomes, simulate_batch


@pytest.mark.parametrize("height", [1.2, 2.0, 3.0])
def test_the_lift_stays_gentle_and_the_launch_comes_with_the_push(height: float) -> None:
    row = pd.Series({
        "push_elevation": 75.0, "q_w": 1.0, "q_x": 0.0, "q_y": 0.0, "q_z": 0.0,
        "push_duration": 0.35, "push_acceleration": 30.0, "spin_x": 0.0, "spin_y": 0.0,
        "spin_z": 3.0, "release_height": height, "sensors_gyro_noise": 0.0,
        "sensors_gyro_bias": 0.0, "sensors_acc_noise": 0.0,
    })  # fmt: skip
    s = throw_scenario(paper_test_1(), row, 5.0)
    h = s.hand
    sc = s.pack(ardrone2())
    lift = hand_series(sc, [h.t_grab + h.t_lift * k / 200 for k in range(201)])
    peak = max(math.hypot(*a) for a in lift[:, H_A : H_A + 3])
    assert peak <= LIFT_ACC * 1.001  # min-jerk peak, computed from the hand's own motion
    o = outcomes(simulate_batch(s))[0]
    assert o.t_launch is not None and h.t_push < o.t_launch < h.t_release
    assert s.duration - h.t_release == pytest.approx(5.0 - 0.8 - h.push_duration)
