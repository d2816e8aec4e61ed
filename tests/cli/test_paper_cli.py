"""``flightlog simulate paper-test-N`` with no options compares the run with the paper;
``flightlog compare --closed-loop`` compares two controllers on a throw's outcome."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli.main import main

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def test_simulate_with_no_options_prints_the_paper_table(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["simulate", "paper-test-1"]) == 0
    out = capsys.readouterr().out
    assert "variant paper-errata-gated" in out
    assert "the paper against this run (" in out
    assert "free fall ends (gamma_a)" in out and "VII.A" in out
    assert "input: ESC start-up fitted to Fig. 6" in out  # inputs say they are inputs
    assert "rotor lag: " in out and "nearest value not recovered" in out  # the sensitivity
    assert "log written" not in out  # no --out: nothing written


def test_simulate_json_marks_inputs_and_measures_the_tumble_in_the_air(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["simulate", "paper-test-2", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    rows = {r["quantity"]: r for r in summary["paper_check"]}
    assert all(r["kind"] == "result" or r["kind"].startswith("input") for r in rows.values())
    tipped = rows["tipped over in flight"]
    assert tipped["kind"] == "result" and tipped["ok"] is True
    assert rows["motors still after the landing reset"]["ok"] is True
    lags = [t for t in summary["sensitivity"] if t["quantity"] == "rotor lag"]
    assert any(t["nominal"] for t in lags) and any(not t["recovered"] for t in lags)
    assert summary["params_digest"] and summary["out"] is None


def test_simulate_writes_the_report_with_the_table(tmp_path: Path) -> None:
    rep = tmp_path / "rep"
    assert main(["simulate", "paper-test-1", "--report", str(rep)]) == 0
    page = (rep / "index.html").read_text()
    assert "Paper vs this run" in page and "7.3s &lt; t &lt; 8.1s" in page


def test_a_throw_that_is_not_the_papers_has_no_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "failed-low-release"]) == 0
    out = capsys.readouterr().out
    assert "CRASHED" in out and "the paper against this run" not in out


def test_compare_closed_loop_puts_the_outcomes_side_by_side(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rep = tmp_path / "cmp"
    log = SAMPLES / "paper-test-2.mcap"
    args = ["compare", str(log), "--variant-b", "paper", "--closed-loop", "--report", str(rep)]
    assert main(args) == 0
    out = capsys.readouterr().out
    lines = {ln.split("  ")[0]: ln for ln in out.splitlines()}
    assert "paper-errata-gated (closed loop)" in out and "paper (closed loop)" in out
    assert lines["recovered"].split()[1:3] == ["yes", "no"]  # the ablation does not recover
    assert lines["crashed"].split()[1:3] == ["no", "yes"]
    data = json.loads((rep / "metrics.json").read_text())
    assert [r["label"] for r in data["runs"]] == [
        "paper-errata-gated (closed loop)", "paper (closed loop)",
    ]  # fmt: skip


def test_compare_closed_loop_refuses_a_trace_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = SAMPLES / "paper-test-1.golden.parquet"
    args = ["compare", str(trace), str(SAMPLES / "paper-test-1.mcap"), "--closed-loop"]
    assert main([*args, "--report", str(tmp_path / "r")]) == 2
    assert "needs a log" in capsys.readouterr().err
