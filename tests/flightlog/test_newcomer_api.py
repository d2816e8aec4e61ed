"""The API and messages a newcomer meets first (issue 24, item 5; notebook views, item 4)."""

from __future__ import annotations

import dataclasses
import html.parser
import itertools
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import flightlog
from cli.main import main
from controller import ControllerParams
from controller.errors import ParameterError
from flightlog.importers import ImportOptions
from flightlog.log.window import TimeWindow

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
LOG = SAMPLES / "paper-test-1.mcap"


class _Tags(html.parser.HTMLParser):
    """Counts opening/closing tags: a cheap well-formedness check of the HTML views."""

    def __init__(self) -> None:
        super().__init__()
        self.open: list[str] = []
        self.seen: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: object) -> None:
        self.seen.append(tag)
        if tag not in ("br", "img"):
            self.open.append(tag)

    def handle_endtag(self, tag: str) -> None:
        assert self.open and self.open.pop() == tag, tag

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def parsed(text: str) -> _Tags:
    p = _Tags()
    p.feed(text)
    p.close()
    assert p.open == [], p.open
    return p


# ---- start=/end= ---------------------------------------------------------------


def test_open_log_takes_start_and_end_like_the_cli() -> None:
    a = flightlog.open_log(LOG, start=5, end="12.5")
    b = flightlog.open_log(LOG, ImportOptions(window=TimeWindow.parse("5", "12.5")))
    for role in b.streams:
        np.testing.assert_array_equal(a[role].to_numpy(), b[role].to_numpy())
    t = a["imu"]["t"].to_numpy()
    assert t[0] >= 5.0 and t[-1] <= 12.5 and len(t) < len(flightlog.open_log(LOG)["imu"])


def test_replay_log_takes_start_and_end_and_leaves_an_opened_log_alone() -> None:
    log = flightlog.open_log(LOG)
    n = len(log["imu"])
    from_log = flightlog.replay_log(log, start=5, end=12)
    from_path = flightlog.replay_log(LOG, start=5, end=12)
    assert len(log["imu"]) == n  # cropped in a copy
    np.testing.assert_array_equal(from_log.trace.data, from_path.trace.data)
    assert from_path.trace.time[0] >= 5.0 and from_path.trace.time[-1] <= 12.0
    assert from_path.trace.events.t_launch == pytest.approx(7.01, abs=0.02)


def test_a_bad_window_names_the_option() -> None:
    with pytest.raises(ParameterError, match="--end"):
        flightlog.open_log(LOG, start=9, end=3)


# ---- ControllerParams.replace ----------------------------------------------------


def test_replace_takes_flat_and_dotted_names() -> None:
    p = ControllerParams()
    assert p.replace(alpha_mu=15).gains == dataclasses.replace(p.gains, alpha_mu=15)
    assert p.replace(**{"recovery.z_min": 2.0}).recovery.z_min == 2.0
    both = p.replace(alpha_mu=15, mass=0.5, variant="paper")
    assert (both.gains.alpha_mu, both.airframe.mass, both.variant) == (15, 0.5, "paper")
    assert both.actuator_scaling.name == p.actuator_scaling.name
    assert p.gains.alpha_mu != 15  # frozen: the original is unchanged


def test_replace_of_an_unknown_name_says_where_names_live() -> None:
    with pytest.raises(ParameterError, match=r"alpha_muu.*gains, recovery, airframe.*alpha_mu"):
        ControllerParams().replace(alpha_muu=15)


# ---- repr, summary, _repr_html_ --------------------------------------------------


def test_flightlog_repr_is_one_short_line_and_html_lists_streams() -> None:
    log = flightlog.open_log(LOG)
    text = repr(log)
    assert "\n" not in text and len(text) < 400
    assert "imu 3601 @ 200 Hz" in text and "paper-test-1.mcap" in text
    lines = log.summary().splitlines()
    imu = next(x for x in lines if x.strip().startswith("imu"))
    assert "3601 samples" in imu and "200.0 Hz" in imu and "0.000-18.000 s" in imu
    tags = parsed(log._repr_html_())
    assert tags.seen.count("tr") == 1 + len(log.streams) and "truth" in tags.text


def test_trace_repr_summary_and_html() -> None:
    trace = flightlog.replay_log(LOG).trace
    text = repr(trace)
    assert "\n" not in text and len(text) < 200
    assert f"launch {trace.events.t_launch:.3f} s" in text
    assert f"recovered {trace.events.t_recovered:.3f} s" in text
    assert trace.events.summary() in trace.summary()
    page = trace._repr_html_()
    tags = parsed(page)
    assert tags.seen.count("polyline") == 3 and "svg" in tags.seen
    assert f"{trace.events.t_launch:.3f} s" in page and "landed" in page
    # the sparkline follows gamma_R: 0 (bottom, y = 86) at the start, 1 (top, y = 4) at
    # t = 12 s, between the recovery (8.7 s) and the reset after landing (17.1 s)
    pts = re.findall(r'stroke="#2ca02c"[^>]*points="([^"]+)"', page)[0].split()
    xy = np.array([[float(v) for v in p.split(",")] for p in pts])
    t0, t1 = trace.time[0], trace.time[-1]
    at12 = xy[np.argmin(np.abs(xy[:, 0] - (4 + (12.0 - t0) * 472 / (t1 - t0)))), 1]
    expect = 4 + (1 - np.interp(12.0, trace.time, trace["gamma_R"])) * 82
    assert xy[0, 1] == pytest.approx(86.0) and at12 == pytest.approx(expect, abs=0.5)
    assert at12 < 10


# ---- sweep messages --------------------------------------------------------------


SWEEP = """
seed = 1
throws = 4
chunk = 2
duration = 3.0
[[compare]]
label = "paper"
"""


def test_rerunning_a_sweep_suggests_resume(tmp_path: Path) -> None:
    from flightlog.errors import OutputError
    from flightlog.sweep.load import load_spec
    from flightlog.sweep.runner import chunk_path, run_sweep

    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    spec = load_spec(path)
    out = tmp_path / "out"

    def fake_chunk(spec: object, k: int) -> object:
        import pandas as pd

        return pd.DataFrame({"throw": [2 * k, 2 * k + 1], "contender": ["paper", "paper"]})

    run_sweep(spec, out, fake_chunk, scheduler="inline", show_progress=False)
    chunk_path(out, 1).unlink()
    with pytest.raises(OutputError, match=r"1 of 2 chunk\(s\) finished: add --resume"):
        run_sweep(spec, out, fake_chunk, scheduler="inline", show_progress=False)
    path.write_text(SWEEP.replace("seed = 1", "seed = 2"))
    with pytest.raises(OutputError, match="holds another sweep"):
        run_sweep(load_spec(path), out, fake_chunk, scheduler="inline", show_progress=False)


def test_ctrl_c_during_a_sweep_says_resume_continues_it(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import flightlog.sweep.runner

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    # Ctrl-C while it runs (cli.sweep imports the runner when the command runs)
    monkeypatch.setattr(flightlog.sweep.runner, "run_sweep", interrupted)
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 130
    assert err[-1].startswith("flightlog sweep: interrupted; the finished chunks are kept in")
    assert str(out) in err[-1] and "same command with --resume" in err[-1]


def test_the_pace_line_comes_once_after_the_first_round(monkeypatch: pytest.MonkeyPatch) -> None:
    """On a fake clock: 20 throws in 4 s is 5 throws/s, so the 20 left take 4 s."""
    import flightlog.sweep.runner as runner
    from flightlog.sweep.runner import Pace

    clock = itertools.chain([100.0, 104.0], itertools.repeat(110.0))
    monkeypatch.setattr(runner.time, "perf_counter", lambda: next(clock))
    pace = Pace(throws=40, first_round=2, show=False)
    assert pace.done(10) is None  # one worker's chunk: not yet a round
    assert pace.done(10) == "sweep: measured 5.0 throws/s on this run: about 4 s left"
    assert pace.done(10) is None  # said once


# ---- simulate: scenario help, empty scenario, provenance in the report -----------


def test_simulate_help_describes_the_scenario_toml_and_its_example_loads(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from plant.builtin import load_scenario

    with pytest.raises(SystemExit):
        main(["simulate", "--help"])
    text = capsys.readouterr().out
    assert "scenario TOML" in text and "[hand]" in text and "empty file is an error" in text
    example = text.split("For example:")[1].split("Unknown keys")[0]
    example = "\n".join(line.strip() for line in example.splitlines())
    path = tmp_path / "high-spin.toml"
    path.write_text(example)
    assert tomllib.loads(example)["hand"]["spin"] == [0.0, 0.0, 12.0]
    sc = load_scenario(path)
    assert (sc.name, sc.duration, sc.hand.release_height) == ("high-spin", 12.0, 2.5)


def test_an_empty_scenario_file_is_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "empty.toml"
    path.write_text("# nothing yet\n")
    assert main(["simulate", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "an empty scenario file" in err[0] and "paper-test-1" in err[0]


def test_a_simulated_runs_report_names_its_scenario_and_seed() -> None:
    from flightlog.report.html import _input_file, _input_sha
    from flightlog.run.replay import file_digest

    toml = SAMPLES / "paper-test-1.toml"
    md = {"scenario": {"name": "paper-test-1"}, "seed": 3, "mode": "closed-loop"}
    assert _input_file(md) == "simulated: scenario paper-test-1 (built-in), seed 3"
    assert _input_sha(md).startswith("none: a built-in scenario")
    md |= {"scenario_file": str(toml), "scenario_sha256": file_digest(toml)}
    assert _input_file(md) == "simulated: scenario paper-test-1 (paper-test-1.toml), seed 3"
    assert _input_sha(md) == f"{file_digest(toml)} (scenario file)"
    assert _input_file({"source": "/x/y.mcap"}) == "y.mcap"
