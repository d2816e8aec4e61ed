"""Events that make sense on the real recordings: no zero-length free falls, no recovery
before a launch, the AR.Drone's handling spike explained, attitude jumps against the gyro."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controller import MIN_FREE_FALL, VARIANTS, ControllerParams, Events
from flightlog.importers import ImportOptions, open_log
from flightlog.log.anomalies import attitude_jumps
from flightlog.report import write_report
from flightlog.report.sources import replay_run
from flightlog.run.info import describe
from flightlog.run.outcome import run_outcome
from flightlog.run.replay import replay

MAPS = Path(__file__).resolve().parents[2] / "sample_logs" / "maps"


def raw_runs_below(x: np.ndarray, level: float = 0.5) -> int:
    """Runs of consecutive samples below ``level``, counted by walking the samples."""
    runs, inside = 0, False
    for v in x:
        if v < level and not inside:
            runs += 1
        inside = v < level
    return runs


def _logs(real_logs: Path) -> dict[str, tuple[Path, ImportOptions | None]]:
    ansfl = ImportOptions(mapping=MAPS / "ansfl.toml")
    return {
        "test.ulg": (real_logs / "test.ulg", None),
        "ardrone": (real_logs / "ardrone_imu.bag", None),
        "ansfl1": (real_logs / "ansfl_vertical_path_1" / "IMU_1.csv", ansfl),
        "ansfl7": (real_logs / "ansfl_vertical_path_7" / "IMU_1.csv", ansfl),
        "sample.ulg": (real_logs / "sample.ulg", None),
    }


@pytest.mark.parametrize("name", ["test.ulg", "ardrone", "ansfl1", "ansfl7", "sample.ulg"])
def test_no_recovery_before_launch_and_no_zero_length_free_falls(
    real_logs: Path, name: str
) -> None:
    path, options = _logs(real_logs)[name]
    trace = replay(path, options=options).trace
    ev = trace.events
    assert all(b - a >= MIN_FREE_FALL - 1e-9 for a, b in ev.free_falls)
    # every gamma_a < 0.5 run is either an event or a counted dip: nothing lost
    assert len(ev.free_falls) + ev.brief_dips == raw_runs_below(trace["gamma_a"])
    for t_rec in ev.recoveries:
        assert ev.t_launch is not None and ev.t_launch <= t_rec
    # a real log cannot say what the ground did, and says so
    assert ev.ground is None
    assert run_outcome(trace)["category"] is None and run_outcome(trace)["crashed"] is None


UNGATED = ControllerParams(variant="paper-errata")
"""The issue's numbers were measured with an ungated default; the default now gates gamma_R
on a free fall (controller.params.VARIANTS), so they are reproduced with this variant."""


def _early(events: Events) -> list[float]:
    return [a.t for a in events.anomalies if a.kind == "handover before launch"]


def test_the_issues_numbers_test_ulg_and_ansfl(real_logs: Path) -> None:
    logs = _logs(real_logs)
    ulg = replay(logs["test.ulg"][0], UNGATED).trace.events
    # issue 10 counted 10 zero-length intervals and a "recovery" 4.18 s before a launch at
    # 6.59 s on a replay that skipped the 3.4 s before test.ulg's first attitude sample;
    # replayed whole (issue 13), the knock at 1.96 s is the launch, and it is no throw
    assert ulg.free_falls == () and ulg.brief_dips == 19
    assert ulg.t_launch == pytest.approx(1.96, abs=0.01)
    assert ulg.anomalies[0].kind == "launch without a throw"
    assert all(t >= ulg.t_launch for t in ulg.recoveries)
    path, options = logs["ansfl1"]
    ans = replay(path, UNGATED, options=options).trace.events
    assert len(ans.free_falls) + ans.brief_dips == 378  # the issue: 378 intervals
    assert ans.brief_dips >= 370 and ans.recoveries == ()
    assert _early(ans) == [pytest.approx(0.60, abs=0.01)]
    # the default's gate: no handover before a free fall, so none before the launch either
    default = replay(logs["test.ulg"][0]).trace.events
    assert default.recoveries == () and _early(default) == []
    assert _early(replay(path, options=options).trace.events) == []


def test_the_ardrone_handling_spike_is_explained(real_logs: Path, tmp_path: Path) -> None:
    # the default's gate keeps gamma_R at 0 until the real drop: it meets the recovery
    default = replay(real_logs / "ardrone_imu.bag").trace
    k = int(np.searchsorted(default.time, 21.40))
    assert default["gamma_R"][k] < 0.01
    assert all(abs(a.t - 21.40) > 0.05 for a in default.events.anomalies)
    result = replay(real_logs / "ardrone_imu.bag", UNGATED)  # what the issue saw
    ev = result.trace.events
    by_kind: dict[str, list[float]] = {}
    for a in ev.anomalies:
        by_kind.setdefault(a.kind, []).append(a.t)
    # the spike at 8.56 s latches gamma_mu with no throw ...
    assert by_kind["launch without a throw"] == [pytest.approx(8.56, abs=0.01)]
    # ... so the real drop at 21.4 s starts with gamma_R already 1
    (late, *_) = by_kind["fall after handover"]
    assert late == pytest.approx(21.40, abs=0.01)
    assert ev.free_falls[0][0] == pytest.approx(21.40, abs=0.01)
    text = next(a.text for a in ev.anomalies if a.t == late)
    assert "gamma_R = 1.00" in text and "8.562" in text
    # and the report says it, in Events and in Warnings, and the zoom caption too
    write_report([replay_run(result)], tmp_path / "r")
    page = (tmp_path / "r" / "index.html").read_text()
    events = page[page.index("<h2>Events</h2>") : page.index("<h2>Metrics</h2>")]
    warnings = page[page.index("<h2>Warnings") : page.index("<h2>Figures</h2>")]
    for part in (events, warnings):
        assert "fall after handover" in part and "launch without a throw" in part
    assert "lies 12.84 s earlier, outside the window" in page


def test_attitude_jumps_against_the_gyro_match_scipy(real_logs: Path) -> None:
    log = open_log(real_logs / "ardrone_imu.bag")
    jumps = attitude_jumps(log)
    first = jumps[0]
    assert first.t == pytest.approx(8.74, abs=0.005)
    # the step's angle, independently: scipy's rotation between the two logged samples
    att = log["attitude"]
    k = int(np.searchsorted(att["t"].to_numpy(), first.t))
    q = att[["q_x", "q_y", "q_z", "q_w"]].to_numpy()[k - 1 : k + 1]  # scipy: scalar last
    angle = np.degrees((Rotation.from_quat(q[0]).inv() * Rotation.from_quat(q[1])).magnitude())
    assert angle == pytest.approx(113.0, abs=1.0)
    assert f"turns {angle:.0f} deg in 16 ms" in first.text
    # logs whose attitude follows their gyro report none
    assert attitude_jumps(open_log(real_logs / "sample.ulg")) == ()
    assert attitude_jumps(open_log(real_logs / "test.ulg")) == ()


def test_info_lists_the_anomalies_with_their_time(real_logs: Path) -> None:
    info = describe(open_log(real_logs / "ardrone_imu.bag"))
    items = info["anomalies"]["items"]
    # the default is gated: the real drop at 21.4 s is a free fall, not a fall after handover
    assert [(round(a["t"], 2), a["kind"]) for a in items][:3] == [
        (8.56, "launch without a throw"), (8.74, "attitude jump"), (57.67, "attitude jump"),
    ]  # fmt: skip
    assert info["anomalies"]["variant"] == ControllerParams().variant


@pytest.mark.parametrize("variant", list(VARIANTS))  # the default is one of them
def test_the_documented_sentence_about_gamma_R_on_the_ground(real_logs: Path, variant: str) -> None:
    readme = (Path(__file__).resolve().parents[2] / "docs/reference/readings.md").read_text()
    assert "`ansfl_vertical_path_1`: 0.5 at 0.60 s,\n  launch at 1.13 s" in readme
    path, options = _logs(real_logs)["ansfl1"]
    trace = replay(path, ControllerParams(variant=variant), options).trace
    launch = trace.events.t_launch
    assert launch == pytest.approx(1.13, abs=0.01)
    before = trace.time < launch  # type: ignore[operator]
    rises = trace.time[before & (trace["gamma_R"] >= 0.5)]
    _, gated = VARIANTS[variant]
    if gated:
        assert len(rises) == 0
    else:
        assert rises[0] == pytest.approx(0.60, abs=0.01)
        assert next(a.kind for a in trace.events.anomalies) == "handover before launch"
    assert all(t >= launch for t in trace.events.recoveries)  # never counted as a recovery
