"""Issue 12, class 5: only regular files (or a ROS 2 bag directory) are read.

A FIFO given as a log, ``--mapping``, ``--params``, scenario, sweep file,
Trace or as a file the map names used to block forever; ``/dev/zero`` was
read until memory ran out.  Each case runs the real command under a short
time limit and asserts: exit 2, one stderr line naming the file and saying
what it is, no traceback, nothing changed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot
from tests.hostile.mapped import write_mapped_pair

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"
TIMEOUT = 60.0  # [s] a blocked read fails the test instead of hanging it


CASES = [
    (["info", "{special}"], "log"),
    (["replay", "{special}"], "log"),
    (["replay", "{log}", "--mapping", "{special}"], "mapping"),
    (["info", "{log}", "--mapping", "{special}"], "mapping"),
    (["replay", "{log}", "--params", "{special}"], "params"),
    (["simulate", "{special}", "--out", "{tmp}/x.mcap"], "scenario"),
    (["sweep", "{special}", "--out", "{tmp}/sw"], "sweep"),
    (["report", "{special}", "--out", "{tmp}/rep"], "Trace"),
    (["golden", "check", "{tmp}", "--params", "{special}"], "params"),
    (["info", "{tmp}/imu.csv", "--mapping", "{tmp}/map.toml"], "named by the map"),
]


@pytest.fixture
def log(tmp_path: Path) -> Path:
    p = tmp_path / "throw.csv"
    shutil.copy(SAMPLES / "synthetic-throw.csv", p)
    return p


@pytest.mark.parametrize("kind", ["fifo", "dev-zero"])
@pytest.mark.parametrize("case", CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_a_non_regular_file_is_refused_at_once(
    case: tuple[list[str], str], kind: str, tmp_path: Path, log: Path
) -> None:
    argv, _ = case
    if kind == "fifo":
        special = tmp_path / "pipe.toml"
        os.mkfifo(special)
        what = "fifo"
    else:
        special = Path("/dev/zero")
        what = "character device"
    # the mapped-CSV case: the map names the special file as its second CSV
    write_mapped_pair(tmp_path, second=str(special), rows=50)
    args = [a.format(special=special, log=log, tmp=tmp_path) for a in argv]
    before = snapshot(tmp_path)
    result = run_cli(args, cwd=tmp_path, timeout=TIMEOUT)
    assert_clean_failure(result, names=special, reason=what)
    assert result.seconds < TIMEOUT
    assert_unchanged(tmp_path, before)


def test_a_ros2_bag_directory_is_still_a_log(tmp_path: Path) -> None:
    bag = tmp_path / "throw.ros2"
    shutil.copytree(SAMPLES / "paper-test-1.ros2", bag)
    result = run_cli(["info", bag], cwd=tmp_path)
    assert result.code == 0, result.stderr


def test_the_case_count() -> None:
    """The report quotes this number: 10 reading paths x FIFO and /dev/zero."""
    assert len(CASES) * 2 == 20
