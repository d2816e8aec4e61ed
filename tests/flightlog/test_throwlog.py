"""A Throw-mode flight as a log (simulated: no public mode-18 log) beside the paper's view."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from flightlog.sweep.throwlog import COPTER_THROW, paper_beside_stages, throw_mode_log
from plant.builtin import paper_test_1


def test_throw_log_events_and_the_paper_beside_them(tmp_path: Path) -> None:
    base = paper_test_1()
    hand = dataclasses.replace(base.hand, t_grab=0.5, t_lift=2.0, t_push=3.0, push_duration=0.3,
                               push_acc=50.0, push_direction=(0.3, 0.0, 1.0),
                               spin=(0.0, 0.0, 1.0), release_height=3.0)  # fmt: skip
    sc = base.replace(hand=hand, duration=9.0, name="throw-demo",
                      pilot=dataclasses.replace(base.pilot, t_land=99.0))  # fmt: skip
    log, res = throw_mode_log(sc)
    assert log.metadata.source.startswith("simulated:")
    mode = [e for e in log.events if e.kind == "mode"]
    assert [(e.text, e.code) for e in mode] == [("THROW", COPTER_THROW)]
    texts = [e.text for e in log.events if e.kind == "message"]
    assert texts[:2] == ["waiting for throw", "throw detected - spooling motors"]
    assert "height achieved - controlling position" in texts
    t_detect = next(e.t for e in log.events if e.text.startswith("throw detected"))
    assert res.outcome.t_release < t_detect < res.outcome.t_release + 0.5  # after the release
    page = paper_beside_stages(log, tmp_path / "rep").read_text()
    assert "throw detected" in page or (tmp_path / "rep" / "switching.png").is_file()
