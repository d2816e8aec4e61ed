"""Reports that state every outcome and figures that do not mislead."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from controller import ControllerParams, Trace
from controller.params import Airframe
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogEvent, LogMetadata, make_stream
from flightlog.report import (
    FIGURES,
    ReportContext,
    Run,
    Trajectory,
    write_report,
)
from flightlog.report.context import break_at
from flightlog.report.figures import actuation as fig_actuation
from flightlog.report.figures import attitude as fig_attitude
from flightlog.report.figures import switching as fig_switching
from flightlog.report.figures import trajectory as fig_trajectory
from flightlog.report.marks import EVENT_KINDS, event_marks
from flightlog.report.sources import replay_run
from flightlog.report.style import DESIRED_STYLES, RUN_STYLES
from flightlog.run.outcome import OUTCOME_FIELDS, run_outcome
from flightlog.run.replay import replay, replay_log
from flightlog.run.to_log import result_to_log
from plant.builtin import failed_low_release
from sim import simulate

CRASH_COLOUR = EVENT_KINDS["crash"][1]


@pytest.fixture(scope="module")
def crash() -> object:
    """A throw that hits the ground hard before the motors have started."""
    sc = failed_low_release()
    sc = sc.replace(
        pilot=dataclasses.replace(sc.pilot, t_land=100.0), duration=sc.hand.t_release + 2.0
    )
    params = ControllerParams(variant="robust")
    plant = dataclasses.replace(params.airframe, esc_startup=20.0)
    return simulate(sc, params, seed=0, plant_airframe=plant)


def closed_loop_run(result: object) -> Run:
    plant = result.plant_frame()  # type: ignore[attr-defined]
    return Run("crash", result.trace, Trajectory.from_truth(plant))  # type: ignore[attr-defined]


def _section(page: str, head: str, nxt: str) -> str:
    return page[page.index(f"<h2>{head}") : page.index(f"<h2>{nxt}")]


def _first_item(html: str) -> str:
    """The first line of text after the section's heading."""
    text = re.sub(r"<[^>]+>", "\n", html[html.index("</h2>") :])
    return next(line for line in text.splitlines() if line.strip())


@pytest.mark.parametrize("mode", ["closed loop", "open-loop replay of its log"])
def test_a_crash_is_the_first_line_of_events_and_warnings(
    crash: object, tmp_path: Path, mode: str
) -> None:
    if mode == "closed loop":
        run = closed_loop_run(crash)
    else:
        run = replay_run(replay_log(result_to_log(crash, truth_rate=25.0)))  # type: ignore[arg-type]
    outcome = crash.outcome  # type: ignore[attr-defined]
    assert run.trace.events.crashed
    write_report([run], tmp_path / "r")
    page = (tmp_path / "r" / "index.html").read_text()
    for head, nxt in (("Events", "Metrics"), ("Warnings", "Figures")):
        first = _first_item(_section(page, head, nxt))
        assert first.startswith(f"CRASHED at {outcome.t_contact:.3f} s"), (head, first)
        assert "before any recovery" in first
    assert "<p>None.</p>" not in _section(page, "Warnings", "Figures")
    o = run_outcome(run.trace)
    assert o["crashed"] is True and o["category"] == "crashed before recovery"
    assert o["impact_speed"] == pytest.approx(outcome.impact_speed, abs=0.03)


def _time_figures(ctx: ReportContext) -> list[tuple[str, Figure]]:
    return [
        (s.name, s.draw(ctx)) for s in FIGURES if s.name != "trajectory" and s.skip(ctx) is None
    ]


def test_a_crash_is_a_d_on_every_time_figure(crash: object) -> None:
    ctx = ReportContext((closed_loop_run(crash),))
    t_crash = crash.outcome.t_contact  # type: ignore[attr-defined]
    for name, fig in _time_figures(ctx):
        letters = {t.get_text() for ax in fig.axes for t in ax.texts}
        assert "d" in letters, name
        for ax in fig.axes:
            ts = [
                seg[0][0]
                for coll in ax.collections
                if isinstance(coll, LineCollection)
                and np.allclose(coll.get_colors()[0][:3], _rgb(CRASH_COLOUR))
                for seg in coll.get_segments()
            ]
            assert ts == [pytest.approx(t_crash)], (name, ts)


def _rgb(hex_colour: str) -> tuple[float, ...]:
    return tuple(int(hex_colour[i : i + 2], 16) / 255 for i in (1, 3, 5))


def test_the_altitude_estimate_is_drawn_whole_until_the_crash_and_not_after(
    crash: object,
) -> None:
    """Issue 22: every value up to the crash is drawn, negative ones too, inside the axis
    (a real log's z = 0 is its origin, not the ground); nothing after the crash."""
    run = closed_loop_run(crash)
    tr = run.trace
    t_crash = crash.outcome.t_contact  # type: ignore[attr-defined]
    assert np.nanmin(tr["z"][tr.time > t_crash]) < -0.5  # the filter does run underground
    fig = fig_actuation.altitude(ReportContext((run,)))
    top = fig.axes[0]
    lines = {ln.get_label(): ln for ln in top.lines}
    est = lines["z altitude (estimate)"]
    x, y = np.asarray(est.get_xdata()), np.asarray(est.get_ydata())
    assert not np.isfinite(y[x > t_crash]).any()
    before = tr["z"][tr.time <= t_crash]
    assert np.nanmin(y) == pytest.approx(np.nanmin(before))  # all of it, below 0 as well
    assert top.get_ylim()[0] <= min(np.nanmin(y), 0.0)  # and inside the axis
    truth = lines["z true (plant)"]
    assert np.nanmin(np.asarray(truth.get_ydata())) >= 0.0  # the truth stops at the ground
    caption = fig_actuation.altitude_caption(ReportContext((run,)))
    assert "crashed" in caption and "not drawn after it" in caption
    assert "z < 0" in caption


def _flightlog(events: list[LogEvent]) -> FlightLog:
    df = synthetic_throw(rate=400.0)
    imu = make_stream(df["t"], **{c: df[c] for c in df.columns if c.startswith(("acc", "gyro"))})
    att = make_stream(df["t"], **{c: df[c] for c in ("q_w", "q_x", "q_y", "q_z")})
    meta = LogMetadata(source="constructed.log", format="test")
    return FlightLog(streams={"imu": imu, "attitude": att}, metadata=meta, events=events)


def test_log_events_are_labelled_marks_on_the_time_axes(tmp_path: Path) -> None:
    events = [LogEvent(1.0, "mode", "STABILIZE", 0), LogEvent(2.1, "mode", "THROW", 18),
              LogEvent(3.5, "message", "Throw detected, motors on")]  # fmt: skip
    run = replay_run(replay_log(_flightlog(events)))
    assert run.log_events == tuple(events)
    marks = [m for m in event_marks(run.trace, 0, run.log_events) if m.kind in ("mode", "message")]
    assert [(m.t, m.kind, m.label) for m in marks] == [(e.t, e.kind, e.text) for e in events]
    ctx = ReportContext((run,))
    fig = fig_switching.acceleration(ctx)
    texts = {t.get_text() for t in fig.axes[0].texts}
    assert {"STABILIZE", "THROW"} <= texts
    assert any(t.startswith("Throw detected") for t in texts)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "flight-mode change (log)" in legend and "message (log)" in legend
    write_report([run], tmp_path / "r")
    page = (tmp_path / "r" / "index.html").read_text()
    assert "3 event(s) the log records" in page and "<td>THROW</td>" in page


def _flipped_trace(tmp_path: Path) -> Trace:
    df = synthetic_throw(rate=400.0, spin=(0.0, 0.0, 9.0))
    path = tmp_path / "spin.csv"
    df.to_csv(path, index=False)
    return replay(path).trace


def test_q_d_is_drawn_in_qs_hemisphere(tmp_path: Path) -> None:
    tr = _flipped_trace(tmp_path)
    q, q_d = tr.quaternion("q"), tr.quaternion("q_d")
    flipped = np.sum(q * q_d, axis=1) < 0
    assert flipped.any()  # the controller's q_d has the far sign at times
    fig = fig_attitude.attitude(ReportContext((Run("spin", tr),)))
    for i, ax in enumerate(fig.axes):
        (drawn,) = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
        y = np.asarray(drawn.get_ydata())
        assert len(y) == len(tr)  # not decimated at this length
        expected = np.where(flipped, -q_d[:, i], q_d[:, i])
        np.testing.assert_allclose(y, expected)


def test_unwrapped_q_d_stays_within_half_a_turn_of_q_without_flicker() -> None:
    ref = np.linspace(0.0, 1080.0, 2000)  # q spins three turns
    far = np.zeros_like(ref)  # q_d holds still: the true error is at most 180 deg
    near = fig_attitude.near_angle(far, ref)
    assert np.all(np.abs(near - ref) <= 180.0 + fig_attitude.TURN_HYSTERESIS + 1e-9)
    assert np.allclose(near % 360.0, 0.0)  # the same attitude, by whole turns
    wobble = 180.0 + 10.0 * np.sin(np.linspace(0, 40, 2000))  # error wobbling around 180 deg
    flips = np.count_nonzero(np.diff(fig_attitude.near_angle(np.zeros(2000), wobble)))
    assert flips == 0


def test_data_gaps_break_the_lines_and_are_hatched() -> None:
    t = np.array([0.0, 0.01, 0.02, 1.5, 1.51])
    tt, yy = break_at(t, t * 2, [(0.02, 1.5)])
    assert np.isnan(yy).sum() == 1 and 0.02 < tt[np.isnan(yy)][0] < 1.5
    df = synthetic_throw(rate=200.0)
    df = df[(df["t"] < 1.0) | (df["t"] > 2.0)]  # one second without data
    log = _flightlog([])
    log.streams["imu"] = log["imu"][(log["imu"]["t"] < 1.0) | (log["imu"]["t"] > 2.0)]
    run = replay_run(replay_log(log))
    ctx = ReportContext((run,))
    assert ctx.gaps(0) and ctx.gaps(0)[0][1] - ctx.gaps(0)[0][0] > 0.9
    fig = fig_actuation.rates_error(ctx)
    line = fig.axes[0].lines[0]
    x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    inside = np.isnan(y) & (x > 1.0) & (x < 2.0)
    assert inside.any()
    assert any(c.get_hatch() for c in fig.axes[0].collections)


def test_the_error_norm_is_drawn(tmp_path: Path) -> None:
    tr = _flipped_trace(tmp_path)
    fig = fig_actuation.rates_error(ReportContext((Run("spin", tr),)))
    (norm,) = [ln for ln in fig.axes[1].lines if ln.get_label() == "‖e‖"]
    expected = np.degrees(np.linalg.norm(np.stack([tr[f"err_{c}"] for c in "xyz"], 1), axis=1))
    np.testing.assert_allclose(np.asarray(norm.get_ydata()), expected)


def test_motor_legend_names_each_motor_from_the_airframe(tmp_path: Path) -> None:
    tr = _flipped_trace(tmp_path)
    names = fig_actuation.motor_names(tr)
    af = Airframe()
    for name, (x, y), spin in zip(names, af.motor_xy, af.motor_spin, strict=True):
        assert ("front" if x > 0 else "rear") in name and ("left" if y > 0 else "right") in name
        assert name.endswith("CCW" if spin > 0 else "CW")
    legend = [
        t.get_text()
        for t in fig_actuation.actuation(ReportContext((Run("a", tr),))).legends[0].get_texts()
    ]
    assert set(names) <= set(legend)


def test_compare_line_styles_never_clash() -> None:
    assert len({*RUN_STYLES, *DESIRED_STYLES}) == 4


def test_trajectory_marks_release_and_impact_and_its_caption_says_where_it_comes_from(
    crash: object,
) -> None:
    closed = ReportContext((closed_loop_run(crash),))
    fig = fig_trajectory.trajectory(closed)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert "release (hand lets go)" in legend and "impact: crash" in legend
    assert "closed-loop" in fig_trajectory.trajectory_caption(closed)
    opened = ReportContext((replay_run(replay_log(result_to_log(crash, truth_rate=25.0))),))  # type: ignore[arg-type]
    caption = fig_trajectory.trajectory_caption(opened)
    assert "truth stream" in caption and "open-loop replay" in caption


def test_outcome_fields_are_the_same_everywhere(crash: object, tmp_path: Path) -> None:
    from flightlog.batch.runner import summarise
    from flightlog.writers import write_log

    path = tmp_path / "crash.mcap"
    write_log(result_to_log(crash, truth_rate=25.0), path)  # type: ignore[arg-type]
    summary = replay(path).summary()
    row = summarise(path, None)
    for key in OUTCOME_FIELDS:
        assert key in summary["outcome"] and key in row
        assert summary["outcome"][key] == row[key]
    assert row["category"] == "crashed before recovery" and row["crashed"] is True
    assert pd.notna(row["impact_speed"])
