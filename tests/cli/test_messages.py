"""Issue 11 item 6: the API and the messages a new user meets."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import flightlog
from cli.main import main
from flightlog.log.synthetic import synthetic_throw
from tests.hostile.harness import REPO

SAMPLES = REPO / "sample_logs"


def test_replay_log_takes_a_path_or_a_flightlog() -> None:
    by_path = flightlog.replay_log(str(SAMPLES / "paper-test-1.mcap"))
    by_log = flightlog.replay_log(flightlog.open_log(SAMPLES / "paper-test-1.mcap"))
    assert by_path.trace.events.t_recovered == by_log.trace.events.t_recovered
    with pytest.raises(TypeError, match=r"FlightLog or the path of a log.*not int"):
        flightlog.replay_log(42)  # type: ignore[arg-type]


def test_a_mistyped_flag_gets_the_subcommand_usage_and_a_suggestion() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "cli.main", "replay", "x.mcap", "--reprot", "out"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stderr.startswith("usage: flightlog replay ")
    assert "unrecognized arguments: --reprot out (did you mean --report?)" in proc.stderr


def test_a_csv_without_the_canonical_columns_points_to_mapping(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "odd.csv"
    csv.write_text("time,ax,ay,az\n0,0,0,9.8\n0.01,0,0,9.8\n")
    assert main(["info", str(csv)]) == 2
    err = capsys.readouterr().err
    assert "--mapping" in err and "sample_logs/maps/ansfl.toml" in err and "odd.csv" in err


def test_closed_loop_without_altitude_says_the_release_height(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "imu.csv"
    synthetic_throw(rate=200.0).to_csv(csv, index=False)  # IMU and attitude, no altitude
    assert main(["replay", str(csv), "--closed-loop", "--json"]) == 0
    out, err = capsys.readouterr()
    json.loads(out)  # stdout is the JSON alone
    assert "no altitude at the release" in err and "1.5 m" in err


def test_warnings_go_to_stderr_and_json_stays_clean(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cut = tmp_path / "cut.mcap"
    shutil.copy(SAMPLES / "paper-test-1.mcap", cut)
    data = cut.read_bytes()
    cut.write_bytes(data[: len(data) * 2 // 3])  # a truncated recording
    assert main(["replay", str(cut), "--json"]) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["warnings"] and "warning" in err and "cut.mcap" in err
    assert main(["replay", str(cut)]) == 0
    out, err = capsys.readouterr()
    assert not any(ln.startswith("warning") for ln in out.splitlines()) and "launch" in out
