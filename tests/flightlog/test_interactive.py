"""The interactive page without a browser: its data levels, its file, the batch index.

The browser tests (``tests/browser``) check the page as a user sees it; these
check what it carries against the Trace it was made from.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flightlog.batch.index import outcome, render_batch_index, report_dirs
from flightlog.log.synthetic import synthetic_throw
from flightlog.report import Run, write_report
from flightlog.report.context import ReportContext
from flightlog.report.figures.catalog import FIGURES
from flightlog.report.interactive.data import (
    WINDOW_AFTER,
    WINDOW_BEFORE,
    build_run_data,
    event_spans,
    merge_windows,
)
from flightlog.report.interactive.panels import sections, signal_table
from flightlog.report.interactive.render import render_interactive
from flightlog.run.replay import replay

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=400.0).to_csv(path, index=False)
    from flightlog.report.sources import replay_run

    return replay_run(replay(path))


def _long(n: int = 200_000, k: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(1)
    t = np.arange(n) * 1e-3
    y = rng.normal(size=(n, k)).cumsum(axis=0)
    y[123_457, 2] = 1e4  # one spike
    y[50_000:50_010, 1] = np.nan  # a gap
    return t, y


def test_small_runs_are_carried_whole():
    t = np.linspace(0.0, 1.0, 500)
    y = np.stack([np.sin(t), np.cos(t)], axis=1)
    d = build_run_data(t, y, ["a", "b"])
    assert d.full and len(d.levels) == 1
    np.testing.assert_array_equal(d.levels[0].t, t)
    np.testing.assert_array_equal(d.levels[0].values, y.astype(np.float32))


def test_levels_keep_every_extreme_and_respect_the_budget():
    t, y = _long()
    spans = [(10.0, 12.0), (150.0, 151.0)]
    d = build_run_data(t, y, list("abcde"), spans, full_budget=0, level_budget=3_000_000)
    assert not d.full and len(d.levels) >= 2
    assert sum(b.nbytes for b in d.levels) <= 3_000_000
    lo, hi = np.nanmin(y, axis=0), np.nanmax(y, axis=0)
    for b in d.levels:  # min/max of every column survives decimation (numpy on the raw data)
        np.testing.assert_allclose(np.nanmin(b.values, axis=0), lo, rtol=1e-6)
        np.testing.assert_allclose(np.nanmax(b.values, axis=0), hi, rtol=1e-6)
        assert np.all(np.diff(b.t) >= 0)
    groups = [b.group for b in d.levels]
    assert groups == sorted(groups, reverse=True)  # coarsest first
    assert groups[0] == pytest.approx(t[-1] * (-(-len(t) // 2048)) / len(t), rel=1e-6)


def test_windows_hold_the_raw_samples_earliest_first_within_budget():
    t, y = _long()
    spans = [(10.0, 12.0), (150.0, 151.0), (180.0, 190.0)]
    row = 8 + 4 * y.shape[1]
    d = build_run_data(t, y, list("abcde"), spans, full_budget=0, window_budget=2500 * row)
    assert len(d.windows) == 1 and d.wanted == 3  # the 2 s window fits, the next does not
    w = d.windows[0]
    inside = (t >= 10.0 - 1e-3) & (t <= 12.0 + 1e-3)
    np.testing.assert_array_equal(w.t, t[inside])
    np.testing.assert_array_equal(w.values, y[inside].astype(np.float32))


def test_event_windows_merge():
    assert merge_windows([(5, 6), (1, 2), (1.5, 3)]) == [(1, 3), (5, 6)]
    spans = event_spans([1.0], [(1.2, 1.6)], [10.0])
    assert spans == [
        (1.0 - WINDOW_BEFORE, 1.6 + WINDOW_AFTER),
        (10.0 - WINDOW_BEFORE, 10.0 + WINDOW_AFTER),
    ]


def test_signal_table_matches_the_trace(run: Run):
    from controller.quaternion import euler_zyx_array

    ctx = ReportContext((run,))
    keys = ["acc_norm", "gyro_x", "eul_yaw", "eulu_roll_d", "F"]
    table = signal_table(ctx, 0, keys)
    tr = run.trace
    np.testing.assert_allclose(table[:, 0], tr["acc_norm"], rtol=1e-6)
    np.testing.assert_allclose(table[:, 1], np.degrees(tr["gyro_x"]), rtol=1e-5, atol=1e-4)
    yaw = np.degrees(euler_zyx_array(tr.quaternion("q"))[:, 2])
    np.testing.assert_allclose(table[:, 2], yaw, atol=1e-3)
    roll_d = np.degrees(euler_zyx_array(tr.quaternion("q_d"), unwrap=True)[:, 0])
    np.testing.assert_allclose(table[:, 3], roll_d, atol=1e-2)
    np.testing.assert_allclose(table[:, 4], tr["F"], rtol=1e-6)


def test_sections_mirror_the_report_figures(run: Run):
    ctx = ReportContext((run,))
    secs, skipped = sections(ctx)
    names = [s.name for s in secs]
    titles = {f.name: f.title for f in FIGURES}
    assert names == [
        "acceleration", "switching", "references", "attitude", "euler", "rates_error", "actuation",
    ]  # fmt: skip
    assert all(s.title == titles[s.name] for s in secs)
    assert [t for t, _ in skipped] == [titles["altitude"]]  # no altitude in this log


def test_page_is_self_contained(run: Run):
    page = render_interactive(ReportContext((run,)), "t")
    assert "<script src=" not in page and "<link" not in page  # no file or CDN
    # no tag loads anything from the network (BokehJS only fetches MathJax for math text,
    # which the page has none of; the browser test checks that nothing is requested)
    assert not re.search(r"""<[a-z]+[^<>]*\s(src|href)=["']https?://""", page)
    assert "Bokeh" in page and "fl-time" in page and "data-fl-interactive" in page


def test_report_writes_and_links_the_interactive_page(tmp_path: Path, run: Run):
    out = write_report([run], tmp_path / "r", formats=("png",))
    assert (out.directory / "interactive.html").is_file()
    assert "href='interactive.html'" in out.index.read_text(encoding="utf-8")


def test_trajectory_view_has_the_path(tmp_path: Path):
    from flightlog.report.interactive.view3d import payload
    from flightlog.report.sources import replay_run

    r = replay_run(replay(REPO / "sample_logs" / "paper-test-1.mcap"))
    assert r.trajectory is not None
    data = payload(ReportContext((r,)))
    assert data is not None
    path = data["runs"][0]
    pos = r.trajectory.position
    assert max(path["z"]) == pytest.approx(float(pos[:, 2].max()), abs=1e-3)  # apex kept
    assert {m["letter"] for m in path["marks"]} >= {"a", "b", "c"}
    assert json.dumps(data)  # JSON-ready


def test_report_dirs_are_unique_and_readable(tmp_path: Path):
    logs = [tmp_path / "a" / "x.bin", tmp_path / "b" / "x.bin", tmp_path / "a" / "y z.csv"]
    dirs = report_dirs(logs, tmp_path / "out")
    names = [d.name for d in dirs.values()]
    assert names == ["a__x.bin", "b__x.bin", "a__y_z.csv"]
    assert len(set(names)) == 3


def test_outcomes():
    assert outcome(None, False, "bad file") == "unreadable"
    assert outcome(None, False, None) == "no launch detected"
    assert outcome(2.0, False, None) == "not recovered (ground unknown)"
    assert outcome(2.0, True, None) == "recovered (ground unknown)"
    assert outcome(2.0, True, None, "recovered, then crashed") == "recovered, then crashed"


def test_index_rows_and_errors():
    table = pd.DataFrame(
        [
            {"log": "logs/a.mcap", "format": "mcap", "duration_s": 8.5, "t_launch": 2.3,
             "t_recovered": 3.6, "recovery_after_launch_s": 1.3, "warnings": 0,
             "warning_text": "", "error": None, "report": "a.mcap", "free_fall_start_s": 2.5,
             "free_fall_s": 0.32, "outcome": "recovered and flew on"},
            {"log": "logs/bad.csv", "error": "logs/bad.csv: not a number in column acc_x"},
        ]
    )  # fmt: skip
    page = render_batch_index(table, "day", [])
    assert page.count("<tr data-outcome=") == 2
    assert "href='a.mcap/interactive.html'" in page and "href='a.mcap/index.html'" in page
    assert "not a number in column acc_x" in page
    assert "1 recovered and flew on, 1 unreadable" in page


def test_batch_cli_writes_reports_and_index(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    from cli.main import main

    logs = tmp_path / "logs"
    logs.mkdir()
    synthetic_throw(rate=200.0).to_csv(logs / "throw.csv", index=False)
    (logs / "broken.csv").write_text("t,acc_x\n0,zero\n", encoding="utf-8")
    out = tmp_path / "out"
    # one log is unreadable: the batch exits 1 unless a partial batch is accepted
    assert main(["replay", str(logs), "--report", str(out), "--workers", "1"]) == 1
    assert "1 of 2 logs unreadable" in capsys.readouterr().err
    out.rename(tmp_path / "first")  # written all the same (a folder flightlog made)
    assert (tmp_path / "first" / "index.html").is_file()
    argv = ["replay", str(logs), "--report", str(out), "--workers", "1", "--allow-partial"]
    assert main(argv) == 0
    assert (out / "index.html").is_file()
    assert (out / "throw.csv" / "interactive.html").is_file()
    assert (out / "throw.csv" / "index.html").is_file()
    assert not (out / "broken.csv").exists()
    page = (out / "index.html").read_text(encoding="utf-8")
    assert "unreadable" in page and "broken.csv" in page
    # a second run refuses the existing folder without --force, and leaves it as it was
    capsys.readouterr()
    assert main(argv) != 0
    assert "use --force" in capsys.readouterr().err
    assert (out / "index.html").read_text(encoding="utf-8") == page


def test_mode_changes_and_messages_are_drawn_and_listed(run: Run):
    import dataclasses

    from flightlog.log.types import LogEvent

    events = (LogEvent(1.5, "mode", "THROW", 18), LogEvent(2.0, "message", "Throw detected"))
    page = render_interactive(ReportContext((dataclasses.replace(run, log_events=events),)), "t")
    assert "mode: THROW (1.500 s)" in page  # the hover text of the event line
    assert "message: Throw detected (2.000 s)" in page
    assert "mode THROW at 1.500 s" in page  # the event list of the zoom bar


def test_comparison_draws_both_runs(run: Run):
    import dataclasses

    other = dataclasses.replace(run, label="robust")
    page = render_interactive(ReportContext((run, other)), "cmp")
    assert "free fall (35) [robust]" in page  # run B's lines, named (JSON escapes the γ)
    assert page.count("data-fl-interactive") == 1


def test_batch_timeline_tells_logs_of_the_same_name_apart():
    from matplotlib.figure import Figure

    from flightlog.batch.figures import timeline

    table = pd.DataFrame(
        {
            "log": ["a/path_1/GT.csv", "a/path_7/GT.csv", "b/test.ulg"],
            "duration_s": [10.0, 12.0, 5.0],
        }
    )
    fig = timeline(table)
    assert isinstance(fig, Figure)
    labels = [t.get_text() for t in fig.axes[0].get_yticklabels()]
    assert labels == ["test.ulg", "path_7/GT.csv", "path_1/GT.csv"]
