"""Events from switch signals built by hand: minimum free fall, recoveries only after a launch,
resets, anomalies, and what the ground did."""

from __future__ import annotations

import numpy as np
import pytest

from controller import (
    MIN_FREE_FALL,
    Anomaly,
    ControllerInputs,
    DeploymentController,
    Events,
    Trace,
)
from controller.events import HANDLING_WINDOW, GroundContact

RATE = 200.0


def signals(duration: float = 20.0) -> tuple[np.ndarray, ...]:
    """Time, gamma_mu, gamma_a, gamma_R: nothing happens (motors off, supported, no handover)."""
    t = np.arange(0.0, duration, 1.0 / RATE)
    return t, np.zeros_like(t), np.ones_like(t), np.zeros_like(t)


def set_from(t: np.ndarray, x: np.ndarray, t0: float, value: float, t1: float = np.inf) -> None:
    x[(t >= t0 - 1e-9) & (t < t1 - 1e-9)] = value


def test_free_falls_shorter_than_the_minimum_are_dips_not_events() -> None:
    t, mu, a, r = signals()
    set_from(t, mu, 4.9, 1.0)
    for t0 in (2.0, 3.0, 3.5):  # one low sample each: 0 s
        set_from(t, a, t0, 0.0, t0 + 1.0 / RATE)
    n_short = round((MIN_FREE_FALL - 0.02) * RATE)  # a run lasting 0.08 s
    set_from(t, a, 6.0, 0.0, 6.0 + n_short / RATE)
    set_from(t, a, 5.0, 0.0, 5.4 + 0.5 / RATE)  # 0.4 s: a free fall
    ev = Events.detect(t, mu, a, r)
    assert ev.free_falls == (pytest.approx((5.0, 5.4)),)
    assert ev.brief_dips == 4


def test_a_run_of_exactly_the_minimum_is_a_free_fall() -> None:
    t, mu, a, r = signals()
    set_from(t, mu, 1.0, 1.0)
    n = round(MIN_FREE_FALL * RATE) + 1  # first to last low tick: MIN_FREE_FALL
    set_from(t, a, 1.2, 0.0, 1.2 + n / RATE)
    ev = Events.detect(t, mu, a, r)
    (start, end), *_ = ev.free_falls
    assert end - start == pytest.approx(MIN_FREE_FALL) and ev.brief_dips == 0


def test_a_handover_before_any_launch_is_an_anomaly_not_a_recovery() -> None:
    t, mu, a, r = signals()
    set_from(t, mu, 0.0, 0.3)  # knocks raised gamma_mu part way
    set_from(t, r, 4.0, 1.0)  # gamma_R reaches 0.5 at 4 s
    set_from(t, mu, 6.5, 1.0)  # the launch comes later
    ev = Events.detect(t, mu, a, r)
    assert ev.recoveries == () and ev.t_recovered is None
    assert ev.launches == (pytest.approx(6.5),)
    kinds = {a.kind: a.t for a in ev.anomalies}
    assert kinds["handover before launch"] == pytest.approx(4.0)
    assert "gamma_mu = 0.30" in next(
        a.text for a in ev.anomalies if a.t == kinds["handover before launch"]
    )


def test_a_recovery_after_a_reset_needs_a_new_launch() -> None:
    t, mu, a, r = signals()
    set_from(t, mu, 1.0, 1.0, 8.0)  # deployment 1, reset at 8 s
    set_from(t, a, 1.2, 0.0, 1.6)
    set_from(t, r, 2.0, 1.0, 8.0)
    set_from(t, r, 10.0, 1.0)  # gamma_R again with gamma_mu back at 0: no launch since the reset
    ev = Events.detect(t, mu, a, r)
    assert ev.recoveries == (pytest.approx(2.0),)
    assert ev.resets == (pytest.approx(8.0),)
    assert [x.kind for x in ev.anomalies] == ["handover before launch"]


def test_a_launch_with_no_free_fall_is_handling_and_a_later_drop_runs_no_recovery() -> None:
    t, mu, a, r = signals(30.0)
    acc = np.full_like(t, 9.8)
    set_from(t, acc, 8.5, 30.0, 8.56)  # a spike while handled
    set_from(t, mu, 8.55, 1.0)
    set_from(t, r, 9.2, 1.0)  # gamma_R hands over while the vehicle is held level
    set_from(t, a, 21.4, 0.0, 21.9)  # the real drop, 13 s later
    ev = Events.detect(t, mu, a, r, acc_norm=acc, alpha_mu=19.6)
    kinds = [(x.kind, round(x.t, 2)) for x in ev.anomalies]
    assert kinds == [("launch without a throw", 8.55), ("fall after handover", 21.4)]
    handling, late = ev.anomalies
    assert f"within {HANDLING_WINDOW:.2f} s" in handling.text and "peak 30.0 m/s^2" in handling.text
    assert "gamma_R = 1.00" in late.text and "9.200" in late.text
    # a throw: the free fall follows the launch at once, nothing to report
    t, mu, a, r = signals()
    set_from(t, mu, 2.0, 1.0)
    set_from(t, a, 2.2, 0.0, 2.6)
    set_from(t, r, 3.0, 1.0)
    assert Events.detect(t, mu, a, r).anomalies == ()


def test_a_handover_after_a_crash_is_not_a_recovery_and_the_crash_comes_first() -> None:
    t, mu, a, r = signals()
    set_from(t, mu, 2.0, 1.0)
    set_from(t, a, 2.2, 0.0, 2.6)
    set_from(t, r, 4.0, 1.0)  # the vehicle lies still after the crash at 3 s
    crash = GroundContact("plant", t_release=2.2, t_contact=3.0, impact_speed=4.3, crashed=True)
    ev = Events.detect(t, mu, a, r, ground=crash)
    assert ev.recoveries == () and ev.crashed
    assert [x.kind for x in ev.anomalies] == ["handover after crash"]
    first = ev.summary().splitlines()[0]
    assert first.startswith("CRASHED at 3.000 s, impact 4.30 m/s, before any recovery")
    assert ev.outcome()["crashed"] is True and ev.outcome()["impact_speed"] == 4.3


def test_ground_and_log_anomalies_survive_the_trace_metadata() -> None:
    t = np.arange(0.0, 4.0, 0.005)
    n = len(t)
    acc = np.tile([0.0, 0.0, 9.81], (n, 1))
    acc[(t > 1.0) & (t < 1.2)] = (0.0, 0.0, 30.0)
    acc[(t >= 1.2) & (t < 1.6)] = 0.0
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    trace = DeploymentController().run(ControllerInputs.from_arrays(t, acc, np.zeros((n, 3)), q))
    ground = GroundContact("truth stream", t_release=1.2, t_contact=1.6, crashed=True)
    marked = trace.with_ground(ground).with_log_anomalies((Anomaly(0.5, "attitude jump", "x"),))
    again = Trace.from_array(marked.data, marked.metadata)
    assert again.events == marked.events
    assert again.events.ground == ground and again.events.anomalies[0].kind == "attitude jump"
