"""Two runs writing one output: one is refused, never both "written" with one report lost.

Two processes are started for real (``python -m cli.main``); the claim file of
:mod:`flightlog.claims` is what the second one finds.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from flightlog.claims import SUFFIX, claim, release
from flightlog.errors import OutputError
from tests.hostile.harness import REPO

SAMPLE = REPO / "sample_logs" / "synthetic-throw.csv"


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "MPLBACKEND": "Agg"}
    return subprocess.Popen(
        [sys.executable, "-m", "cli.main", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def test_second_writer_of_a_report_folder_is_refused(tmp_path: Path) -> None:
    log = tmp_path / "throw.csv"
    shutil.copy(SAMPLE, log)
    args = ["replay", str(log), "--report", "rep"]
    first = _start(args, tmp_path)
    claim_file = tmp_path / f".rep{SUFFIX}"
    deadline = time.monotonic() + 120
    while not claim_file.exists() and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    assert claim_file.exists(), "the first run never claimed its output"
    second = _start(args, tmp_path)
    out2, err2 = second.communicate(timeout=300)
    out1, err1 = first.communicate(timeout=600)
    assert first.returncode == 0, err1
    assert "report written to" in out1
    assert second.returncode == 2, (out2, err2)
    assert "report written" not in out2
    lines = [x for x in err2.splitlines() if x.strip()]
    assert len(lines) == 1 and "is writing this --report output now" in lines[0], err2
    assert f"process {first.pid}" in lines[0]
    assert (tmp_path / "rep" / "index.html").is_file()
    assert not claim_file.exists()  # released once the report was published


def test_two_writers_started_together_never_both_succeed(tmp_path: Path) -> None:
    log = tmp_path / "throw.csv"
    shutil.copy(SAMPLE, log)
    args = ["replay", str(log), "--report", "rep"]
    procs = [_start(args, tmp_path) for _ in range(2)]
    results = [p.communicate(timeout=600) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], results
    refused = next(r for p, r in zip(procs, results, strict=True) if p.returncode == 2)
    assert "is writing" in refused[1] or "exists (use --force" in refused[1], refused
    assert (tmp_path / "rep" / "index.html").is_file()


def test_a_dead_runs_claim_is_taken_over_and_a_live_ones_is_not(tmp_path: Path) -> None:
    target = tmp_path / "out.parquet"
    where = tmp_path / f".out.parquet{SUFFIX}"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        where.write_text(f"{sleeper.pid}\n")
        with pytest.raises(OutputError, match=f"process {sleeper.pid}"):
            claim(target, "--out")
    finally:
        sleeper.kill()
        sleeper.wait()
    claim(target, "--out")  # its process is gone now: taken over
    assert where.read_text().strip() == str(os.getpid())
    release(target)
    assert not where.exists()
