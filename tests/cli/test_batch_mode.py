"""Issue 11 item 4: batch mode that can be trusted."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from flightlog.batch.runner import scan_logs
from flightlog.log.synthetic import synthetic_throw

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"

MAP = """\
[time]
column = "time"
unit = "s"

[imu]
acc = { columns = ["ax", "ay", "az"], unit = "m/s^2" }
gyro = { columns = ["wx", "wy", "wz"], unit = "deg/s" }
"""


def mapped_day(tmp_path: Path) -> Path:
    """Two CSVs in a layout only the map explains (gyro in deg/s, other column names)."""
    d = tmp_path / "day"
    d.mkdir()
    for name, t_ground in (("a.csv", 1.0), ("b.csv", 2.0)):
        df = synthetic_throw(rate=200.0, t_ground=t_ground)
        out = pd.DataFrame({"time": df["t"]})
        for axis in "xyz":
            out[f"a{axis}"] = df[f"acc_{axis}"]
            out[f"w{axis}"] = df[f"gyro_{axis}"] * 180.0 / 3.141592653589793
        out.to_csv(d / name, index=False)
    (tmp_path / "map.toml").write_text(MAP)
    return d


def test_mapping_applies_to_every_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = mapped_day(tmp_path)
    assert main(["replay", str(d), "--workers", "1", "--json"]) == 1  # unmapped: unreadable
    rows = json.loads(capsys.readouterr().out)
    assert all("--mapping" in r["error"] for r in rows)  # ... and the error says what to do
    args = ["replay", str(d), "--workers", "1", "--mapping", str(tmp_path / "map.toml"), "--json"]
    assert main(args) == 0
    rows = {Path(r["log"]).name: r for r in json.loads(capsys.readouterr().out)}
    assert rows["a.csv"]["error"] is None and rows["b.csv"]["error"] is None
    assert rows["a.csv"]["t_launch"] == pytest.approx(1.0, abs=0.05)
    assert rows["b.csv"]["t_launch"] == pytest.approx(2.0, abs=0.05)


def test_a_glob_never_enters_a_ros2_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    logs = tmp_path / "logs"
    (logs / "monday").mkdir(parents=True)
    shutil.copy(SAMPLES / "paper-test-1.mcap", logs / "monday" / "throw.mcap")
    shutil.copytree(SAMPLES / "paper-test-1.ros2-mcap", logs / "monday" / "bag.ros2-mcap")
    scan = scan_logs(str(logs / "**" / "*.mcap"))
    assert [p.name for p in scan.logs] == ["throw.mcap"]  # not the bag's own .mcap storage
    assert main(["replay", str(logs / "**" / "*.mcap"), "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "1 logs replayed, 0 skipped (not a log), 0 unreadable" in out
    assert "no supported stream" not in out
    # the directory walk lists the bag once, as a log
    assert sorted(p.name for p in scan_logs(logs).logs) == ["bag.ros2-mcap", "throw.mcap"]


def test_exit_code_counts_unreadable_logs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "bad"
    d.mkdir()
    (d / "x.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    (d / "y.mcap").write_bytes(b"\x89MCAP0\r\n" + b"\x01" * 10)
    (d / "readme.md").write_text("notes")
    assert main(["replay", str(d), "--workers", "1"]) == 1
    out, err = capsys.readouterr()
    assert "0 logs replayed, 1 skipped (not a log), 2 unreadable" in out
    assert "2 of 2 logs unreadable" in err
    assert main(["replay", str(d), "--workers", "1", "--allow-partial"]) == 0


def test_summary_on_one_log_says_what_to_use(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(SAMPLES / "synthetic-throw.csv"), "--summary", "s.csv"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "--json" in err and "--out" in err and "one log" in err
    assert not Path("s.csv").exists()
