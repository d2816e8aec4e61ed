"""A contender's report carries only what applies to it (issue 22, item 3).

The PX4 throw launch flying a 4 m/s throw from 1.5 m on the AR.Drone's 1.0 s ESC
start-up: it detects the throw on the way down (at 5 m/s) and the motors come too
late, so it crashes.  Its report names the contender, has no paper table (the
paper's claims are about the paper's controller, even on paper test 1's scenario),
lists none of the paper's switch anomalies, and its stage list ends at the crash.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from flightlog.report.build import write_report
from flightlog.sweep.throwlog import SWITCH_ANOMALIES, contender_runs
from plant.builtin import paper_test_1
from plant.scenario import Scenario
from sim import simulate
from sim.contenders import Px4Throw


def _low_throw() -> Scenario:
    base = paper_test_1()
    hand = dataclasses.replace(base.hand, t_grab=0.5, t_lift=2.0, t_push=3.0, push_duration=0.3,
                               push_acc=2 * 4.0 / 0.3, push_direction=(0.3, 0.0, 1.0),
                               spin=(0.0, 0.0, 1.0), release_height=1.5,
                               hold_attitude=(1.0, 0.0, 0.0, 0.0), spin_time=0.0)  # fmt: skip
    return base.replace(hand=hand, duration=8.0, pilot=dataclasses.replace(base.pilot, t_land=99.0))


def test_contender_report_carries_only_what_applies(tmp_path: Path) -> None:
    res = simulate(_low_throw(), contender=Px4Throw(), gps=True)
    g = res.trace.events.ground
    assert g is not None and g.crashed, res.outcome.summary()
    t_crash = g.t_crash or g.t_contact
    assert t_crash is not None
    # the strategy's own stage record goes on after the crash (what the issue saw) ...
    assert any(t > t_crash for t, _, _ in res.stage_changes())
    (run,) = contender_runs([("px4-throw", res)])
    # ... the report's stage list does not
    assert run.log_events and all(e.t <= t_crash for e in run.log_events)
    assert not [a for a in run.trace.events.anomalies if a.kind in SWITCH_ANOMALIES]
    page = write_report([run], tmp_path / "rep", title="px4").index.read_text()
    assert "contender px4-throw" in page
    assert "Paper vs this run" not in page
    assert "variant paper-errata-gated" not in page
