"""``flightlog replay --report/--rerun``, ``flightlog report`` and ``flightlog compare``."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from flightlog.log.synthetic import synthetic_throw


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=200.0).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def trace_file(tmp_path_factory: pytest.TempPathFactory, log: Path) -> Path:
    out = tmp_path_factory.mktemp("trace") / "throw.parquet"
    assert main(["replay", str(log), "--out", str(out)]) == 0
    return out


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def test_replay_writes_report_and_rerun(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep, rrd = tmp_path / "rep", tmp_path / "run.rrd"
    assert main(["replay", str(log), "--report", str(rep), "--rerun", str(rrd), "--svg"]) == 0
    out = capsys.readouterr().out
    assert f"report written to {rep / 'index.html'}" in out
    assert f"rerun recording written to {rrd}" in out
    assert (rep / "switching.png").is_file() and (rep / "switching.svg").is_file()
    assert rrd.is_file() and rrd.stat().st_size > 0


def test_replay_json_names_the_outputs(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "rep"
    assert main(["replay", str(log), "--report", str(rep), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["report"] == str(rep / "index.html")


def test_replay_refuses_a_non_empty_report_dir_before_replaying(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "rep"
    rep.mkdir()
    (rep / "notes.txt").write_text("keep")
    trace = tmp_path / "t.csv"
    assert main(["replay", str(log), "--report", str(rep), "--out", str(trace)]) == 2
    assert "holds files flightlog did not write" in _one_line_error(capsys)
    assert not trace.exists()  # refused before any work
    assert main(["replay", str(log), "--report", str(rep), "--force"]) == 2  # not even forced
    assert "holds files flightlog did not write" in _one_line_error(capsys)
    assert [p.name for p in rep.iterdir()] == ["notes.txt"]
    (rep / "notes.txt").unlink()
    assert main(["replay", str(log), "--report", str(rep)]) == 0  # an empty folder is filled
    assert main(["replay", str(log), "--report", str(rep), "--force"]) == 0  # its own: replaced
    assert (rep / "index.html").is_file()


def test_report_of_a_trace_file(
    tmp_path: Path, trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "rep"
    assert main(["report", str(trace_file), "--out", str(rep)]) == 0
    out = capsys.readouterr().out
    assert "report written to" in out and "not drawn: altitude" in out
    page = (rep / "index.html").read_text()
    assert "throw.csv" in page and "throw.parquet" in page  # the log and the Trace file
    assert (rep / "switching.png").is_file() and not list(rep.glob("*.svg"))  # SVG: --svg
    assert main(["report", str(trace_file), "--out", str(rep)]) == 2
    assert "exists (use --force to replace it)" in _one_line_error(capsys)


def test_report_of_a_wrong_shaped_trace(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"t": [0.0, 1.0], "foo": [1.0, 2.0]}).to_csv(bad, index=False)
    assert main(["report", str(bad), "--out", str(tmp_path / "rep")]) == 2
    assert "not a Trace: missing column(s)" in _one_line_error(capsys)
    assert not (tmp_path / "rep").exists()
    assert main(["report", str(log), "--out", str(tmp_path / "rep")]) == 2  # a log, not a Trace
    assert "not a Trace" in _one_line_error(capsys)


def test_compare_two_traces_overlays_both_labels(
    tmp_path: Path, log: Path, trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "robust.csv"
    assert main(["replay", str(log), "--variant", "robust", "--out", str(other)]) == 0
    rep = tmp_path / "cmp"
    args = ["compare", str(trace_file), str(other), "--report", str(rep), "--svg"]
    assert main([*args, "--labels", "paper", "robust"]) == 0
    page = (rep / "index.html").read_text()
    assert "<th>paper</th>" in page and "<th>robust</th>" in page
    assert "Differences" in page and "variant" in page
    svg = (rep / "switching.svg").read_text()
    assert "paper (solid)" in svg and "robust (dash-dot)" in svg
    assert "comparison written to" in capsys.readouterr().out


def test_compare_settings_on_one_log(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "cmp"
    assert main(["compare", str(log), "--variant-b", "paper", "--report", str(rep)]) == 0
    out = capsys.readouterr().out
    assert "paper-errata-gated" in out and "paper" in out  # the default, the ablation
    data = json.loads((rep / "metrics.json").read_text())
    assert [r["label"] for r in data["runs"]] == ["paper-errata-gated", "paper"]


def test_compare_rejects_settings_for_a_trace_file(
    tmp_path: Path, log: Path, trace_file: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["compare", str(trace_file), str(log), "--variant-a", "robust"]
    assert main([*args, "--report", str(tmp_path / "cmp")]) == 2
    assert "is a Trace file" in _one_line_error(capsys)
    assert not (tmp_path / "cmp").exists()


def test_closed_loop_sample_draws_its_trajectory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "paper-test-1.mcap"
    assert sample.is_file(), (
        f"{sample} is committed; regenerate it with sample_logs/make_samples.py"
    )
    rep, rrd = tmp_path / "rep", tmp_path / "run.rrd"
    assert main(["replay", str(sample), "--report", str(rep), "--rerun", str(rrd)]) == 0
    assert (rep / "trajectory.png").is_file() and (rep / "altitude.png").is_file()
    from rerun.chunk import RrdReader

    entities = {c.entity_path for c in RrdReader(rrd).store().stream()}
    assert {"/world/path", "/world/vehicle", "/signals/altitude"} <= entities
