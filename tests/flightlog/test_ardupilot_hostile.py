"""Damaged ArduPilot files through the real command: what is intact is read, the rest is one line.

Each case is cut from or made next to a real log in ``tmp_path``; the command
runs in a fresh interpreter (:mod:`tests.hostile.harness`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot


def _cut(src: Path, dst: Path, n: int) -> Path:
    dst.write_bytes(src.read_bytes()[:n])
    return dst


@pytest.mark.parametrize(
    ("name", "size", "warning"),
    [
        ("dronekit-la-testdata_log171.bin", 1_500_000, "ends inside a record"),
        ("dronekit-python_flight.tlog", 700_000, "ends inside a MAVLink packet"),
    ],
)
def test_truncated_file_reads_what_is_intact(
    tmp_path: Path, real_logs: Path, name: str, size: int, warning: str
) -> None:
    path = _cut(real_logs / "ardupilot" / name, tmp_path / name, size)
    before = snapshot(tmp_path)
    result = run_cli(["info", path])
    assert result.code == 0, result.stderr
    assert warning in result.stdout and "imu" in result.stdout
    assert_unchanged(tmp_path, before)


@pytest.mark.parametrize(
    ("name", "head", "reason"),
    [
        ("junk.bin", b"\xa3\x95\x80", "no record has a TimeUS or TimeMS clock"),
        ("junk.tlog", None, "no autopilot HEARTBEAT"),
        ("junk.log", b"FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n", "clock"),
    ],
)
def test_junk_is_one_clean_error_line(
    tmp_path: Path, real_logs: Path, name: str, head: bytes | None, reason: str
) -> None:
    if head is None:  # a real tlog's first packet, then noise
        head = (real_logs / "ardupilot" / "cuav_flight.tlog").read_bytes()[:100]
    path = tmp_path / name
    noise = np.random.default_rng(0).bytes(50_000)  # seeded: the same bytes every run
    path.write_bytes(head + (noise if name != "junk.log" else b"IMU, 1, 2\n"))
    before = snapshot(tmp_path)
    for command in ("info", "replay"):
        assert_clean_failure(run_cli([command, path]), path, reason)
    assert_unchanged(tmp_path, before)
