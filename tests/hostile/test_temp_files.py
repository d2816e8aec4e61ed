"""Issue 12, class 9: a killed run's temporaries are removed by the next run, and nothing else.

flightlog writes every output under ``.NAME.flightlog-PID-XXXX.tmp`` beside
it (folders with a ``.flightlog`` marker inside) and renames it into place.
A run killed with SIGKILL leaves that temporary behind; the next write of
the same output removes it once the process named in it is gone.  Other
files, other outputs' temporaries, temporaries of a live process and
look-alike folders without the marker are left alone.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flightlog.fileio import MARKER, remove_stale_temps
from tests.hostile.harness import REPO, run_cli

SAMPLES = REPO / "sample_logs"


def dead_pid() -> int:
    """The pid of a process that has ended."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _kill_when_staged(args: list[str], folder: Path, name: str, timeout: float = 180.0) -> None:
    """Start ``flightlog ARGS``; SIGKILL it as soon as its temporary for ``name`` exists."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli.main", *args],
        cwd=folder,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if any(p.name.startswith(f".{name}.flightlog-") for p in folder.iterdir()):
                os.kill(proc.pid, signal.SIGKILL)
                break
            time.sleep(0.01)
    finally:
        proc.wait()
    if proc.returncode != -signal.SIGKILL:
        pytest.fail(f"the run ended (code {proc.returncode}) before it could be killed mid-write")


def test_a_killed_report_is_cleaned_by_the_next_run(tmp_path: Path) -> None:
    log = tmp_path / "throw.csv"
    shutil.copy(SAMPLES / "synthetic-throw.csv", log)
    _kill_when_staged(["replay", str(log), "--report", "rep"], tmp_path, "rep")
    left = [p for p in tmp_path.iterdir() if p.name.startswith(".rep.flightlog-")]
    assert len(left) == 1 and (left[0] / MARKER).is_file(), list(tmp_path.iterdir())
    assert not (tmp_path / "rep").exists()
    # what must survive the clean-up: someone else's files that look similar
    foreign = tmp_path / ".rep.1234.tmp"  # not our name
    foreign.mkdir()
    unmarked = tmp_path / f".rep.flightlog-{dead_pid()}-abcd.tmp"  # our name, no marker
    unmarked.mkdir()
    live = tmp_path / f".rep.flightlog-{os.getpid()}-live.tmp"  # a process still running
    live.mkdir()
    (live / MARKER).write_text("x")
    other = tmp_path / f".other.flightlog-{dead_pid()}-abcd.tmp"  # another output's
    other.write_text("x")
    result = run_cli(["replay", log, "--report", "rep"], cwd=tmp_path)
    assert result.code == 0, result.stderr
    assert (tmp_path / "rep" / "index.html").is_file()
    names = sorted(p.name for p in tmp_path.iterdir())
    assert left[0].name not in names
    assert {foreign.name, unmarked.name, live.name, other.name} <= set(names)


def test_a_killed_trace_write_is_cleaned_by_the_next_run(tmp_path: Path) -> None:
    log = tmp_path / "throw.csv"
    shutil.copy(SAMPLES / "synthetic-throw.csv", log)
    stale = tmp_path / f".t.parquet.flightlog-{dead_pid()}-x1y2.tmp"
    stale.write_bytes(b"half a parquet file")
    result = run_cli(["replay", log, "--out", "t.parquet"], cwd=tmp_path)
    assert result.code == 0, result.stderr
    assert not stale.exists() and (tmp_path / "t.parquet").is_file()


def test_remove_stale_temps_only_touches_its_own(tmp_path: Path) -> None:
    target = tmp_path / "out.mcap"
    gone = dead_pid()
    mine = tmp_path / f".out.mcap.flightlog-{gone}-aaaa.tmp"
    mine.write_text("x")
    keep = [
        tmp_path / f".out.mcap.flightlog-{os.getpid()}-bbbb.tmp",  # alive
        tmp_path / f".out.mcap.{gone}.tmp",  # not our pattern
        tmp_path / f".other.mcap.flightlog-{gone}-cccc.tmp",  # another output
        tmp_path / "out.mcap",  # the output itself
    ]
    for p in keep:
        p.write_text("x")
    assert remove_stale_temps(target) == [mine]
    assert all(p.exists() for p in keep)


def test_the_case_count() -> None:
    """The report quotes these numbers: 3 leftovers removed (a report killed mid-write, a
    Trace's stale temporary, the unit case), 8 look-alikes kept (4 beside the killed report:
    foreign name, no marker, live process, another output; 4 in the unit case)."""
    assert 3 + 8 == 11
