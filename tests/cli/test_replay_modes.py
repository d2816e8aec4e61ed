"""``flightlog replay`` on a directory or glob (batch), and ``--closed-loop``."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from flightlog.log.synthetic import synthetic_throw
from plant.scenario import Scenario

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def day_of_logs(tmp_path: Path) -> Path:
    d = tmp_path / "day"
    (d / "morning").mkdir(parents=True)
    synthetic_throw(rate=200.0, spin=(0.0, 0.0, 4.0)).to_csv(d / "morning" / "a.csv", index=False)
    synthetic_throw(rate=200.0, t_ground=1.0).to_csv(d / "b.csv", index=False)
    shutil.copy(SAMPLES / "paper-test-1.mcap", d / "c.mcap")
    shutil.copytree(SAMPLES / "paper-test-1.ros2", d / "c.ros2")
    (d / "notes.txt").write_text("not a log\n")
    (d / "broken.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    return d


def test_batch_replay_of_a_directory(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = day_of_logs(tmp_path)
    summary = tmp_path / "summary.csv"
    # one log is unreadable: exit 1 (documented), unless a partial batch is accepted
    assert main(["replay", str(d), "--workers", "1", "--summary", str(summary)]) == 1
    out, err = capsys.readouterr()
    assert "4 logs replayed, 1 skipped (not a log), 1 unreadable" in out  # notes.txt
    assert "1 of 5 logs unreadable" in err and "--allow-partial" in err
    args = ["replay", str(d), "--workers", "1", "--summary", str(summary), "--allow-partial"]
    assert main(args) == 2  # the summary exists now
    assert main([*args, "--force"]) == 0
    capsys.readouterr()
    table = pd.read_csv(summary)
    by_name = {
        Path(p).name: row for p, row in zip(table["log"], table.to_dict("records"), strict=True)
    }
    assert set(by_name) == {"a.csv", "b.csv", "c.mcap", "c.ros2", "broken.mcap"}
    assert by_name["b.csv"]["t_launch"] == pytest.approx(1.0, abs=0.05)
    assert by_name["a.csv"]["t_launch"] == pytest.approx(2.0, abs=0.05)
    # the same throw in two formats gives the same events
    assert by_name["c.mcap"]["t_recovered"] == by_name["c.ros2"]["t_recovered"]
    assert "broken.mcap" in str(by_name["broken.mcap"]["error"])


def test_batch_replay_on_the_dask_backend_matches_inline(tmp_path: Path) -> None:
    from flightlog.batch.runner import find_logs, replay_many

    d = day_of_logs(tmp_path)
    logs = find_logs(str(d / "**" / "*.csv"))
    assert [p.name for p in logs] == ["b.csv", "a.csv"] or [p.name for p in logs] == [
        "a.csv",
        "b.csv",
    ]
    inline = replay_many(logs, scheduler="inline", show_progress=False)
    dask = replay_many(logs, workers=2, show_progress=False)
    pd.testing.assert_frame_equal(inline, dask)


def test_batch_refuses_single_outputs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = day_of_logs(tmp_path)
    assert main(["replay", str(d), "--out", str(tmp_path / "t.csv")]) == 2
    assert "in batch mode use --summary" in capsys.readouterr().err


def test_closed_loop_replay_flies_the_plant_from_the_logged_release(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = SAMPLES / "paper-test-1.mcap"
    out = tmp_path / "cl.parquet"
    args = ["replay", str(log), "--closed-loop", "--json"]
    assert main([*args, "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["mode"] == "closed-loop"
    hand = Scenario.from_toml(SAMPLES / "paper-test-1.toml").hand
    assert summary["release_from_log_s"] == pytest.approx(hand.t_release, abs=0.05)
    assert summary["outcome"]["recovered"] is True
    assert out.is_file()
