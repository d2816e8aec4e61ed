"""``flightlog replay FILE.csv --out TRACE.csv`` on the canonical CSV."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from controller import TRACE_COLUMNS
from flightlog.log.synthetic import synthetic_throw
from flightlog.run.trace_io import read_trace


def test_replay_csv_writes_trace_and_prints_events(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "throw.csv"
    synthetic_throw(rate=200.0).to_csv(log, index=False)
    out = tmp_path / "trace.csv"
    assert main(["replay", str(log), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "launch (gamma_mu >= 0.5):   2.0" in text
    assert "free fall (gamma_a < 0.5):  2.3" in text
    assert "recovered (gamma_R >= 0.5): " in text and "none" not in text.split("recovered")[1]
    df = pd.read_csv(out)
    assert list(df.columns) == list(TRACE_COLUMNS)
    assert len(df) == 6.7 * 200
    trace = read_trace(out)
    assert trace.events.t_launch == pytest.approx(2.0, abs=0.05)


def test_replay_bundled_sample(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "synthetic-throw.csv"
    assert main(["replay", str(sample), "--json"]) == 0
    assert '"t_launch"' in capsys.readouterr().out


def test_refuses_to_write_over_the_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "throw.csv"
    synthetic_throw(rate=100.0).to_csv(log, index=False)
    before = log.read_bytes()
    assert main(["replay", str(log), "--out", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refusing to write over the input" in err[0]
    assert log.read_bytes() == before


def test_bad_params_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "throw.csv"
    synthetic_throw(rate=100.0).to_csv(log, index=False)
    params = tmp_path / "p.toml"
    params.write_text("[gains]\nK_x = 1\n")
    assert main(["replay", str(log), "--params", str(params)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "gains.K_x" in err[0] and "Traceback" not in err[0]
