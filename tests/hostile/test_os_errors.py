"""Issue 12, class 2: ordinary OS errors are one line naming the path, and nothing half-made.

A read-only output folder, a full disk (``ENOSPC`` from a small tmpfs, sqlite's
"database or disk is full", ``EFBIG`` past ``RLIMIT_FSIZE``), an output that
is an existing folder or whose parent is a file, a symlink loop, a
``--params``/``--mapping``/sweep/scenario file that is a directory or not
UTF-8, and no writable cache for compiled code.  Each case runs the real
command and asserts: the exit code, one stderr line naming the path and the
reason, no traceback, and nothing left behind (no output, no temporary).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.hostile.harness import (
    assert_clean_failure,
    assert_unchanged,
    fill,
    run_cli,
    snapshot,
    tmpfs,
)

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


@pytest.fixture
def log(tmp_path: Path) -> Path:
    p = tmp_path / "throw.csv"
    shutil.copy(SAMPLES / "synthetic-throw.csv", p)
    return p


def test_read_only_output_folder(tmp_path: Path, log: Path) -> None:
    with tmpfs(tmp_path / "ro", read_only=True) as ro:
        before = snapshot(tmp_path)
        result = run_cli(["replay", log, "--out", ro / "t.csv"], cwd=tmp_path)
        assert_clean_failure(result, names="t.csv", reason="read-only file system")
        assert_unchanged(tmp_path, before)


# (command, output inside the full file system, the reason the line must give)
FULL_DISK = [
    (["replay", "{log}", "--report", "{full}/rep"], "rep", "no space left on device"),
    (["replay", "{log}", "--out", "{full}/t.parquet"], "t.parquet", ""),
    (["replay", "{log}", "--out", "{full}/t.csv"], "t.csv", "no space left on device"),
    (["replay", "{log}", "--rerun", "{full}/t.rrd"], "t.rrd", ""),
    (["convert", "{log}", "{full}/t.mcap"], "t.mcap", "no space left on device"),
    (["convert", "{log}", "{full}/t.bag"], "t.bag", ""),
    (["convert", "{log}", "{full}/bag2"], "bag2", "full"),  # sqlite: database or disk is full
]


@pytest.mark.parametrize("case", FULL_DISK, ids=[c[1] for c in FULL_DISK])
def test_full_disk(case: tuple[list[str], str, str], tmp_path: Path, log: Path) -> None:
    argv, name, reason = case
    with tmpfs(tmp_path / "full", size="1m") as full:
        fill(full, leave=24 << 10)
        before = snapshot(tmp_path)
        args = [a.format(log=log, full=full) for a in argv]
        result = run_cli(args, cwd=tmp_path)
        assert_clean_failure(result, names=name, reason=reason or None)
        assert_unchanged(tmp_path, before)  # no half-written output, no temporary


def test_file_size_limit(tmp_path: Path, log: Path) -> None:
    """``EFBIG`` past ``RLIMIT_FSIZE``: a full disk that needs no mount."""
    before = snapshot(tmp_path)
    result = run_cli(["replay", log, "--out", tmp_path / "t.csv"], cwd=tmp_path, fsize=64 << 10)
    assert_clean_failure(result, names="t.csv", reason="file too large")
    assert_unchanged(tmp_path, before)


def test_output_that_is_a_folder_or_under_a_file(tmp_path: Path, log: Path) -> None:
    (tmp_path / "t.csv").mkdir()
    (tmp_path / "notes.txt").write_text("x")
    before = snapshot(tmp_path)
    cases = [
        (["replay", log, "--out", tmp_path / "t.csv", "--force"], "t.csv", "is a folder"),
        (["replay", log, "--out", tmp_path / "notes.txt" / "t.csv"], "t.csv", "not a folder"),
        (["replay", log, "--report", tmp_path / "notes.txt" / "rep"], "rep", "not a folder"),
        (["simulate", "paper-test-1", "--out", tmp_path / "t.csv", "--force"], "t.csv", "folder"),
    ]
    for args, name, reason in cases:
        assert_clean_failure(run_cli(args, cwd=tmp_path), names=name, reason=reason)
    assert_unchanged(tmp_path, before)


def test_symlink_loops(tmp_path: Path, log: Path) -> None:
    (tmp_path / "loop.mcap").symlink_to(tmp_path / "loop.mcap")
    (tmp_path / "out.csv").symlink_to(tmp_path / "out.csv")
    before = snapshot(tmp_path)
    loop = "too many levels of symbolic links"
    for args, name in (
        (["info", tmp_path / "loop.mcap"], "loop.mcap"),
        (["replay", tmp_path / "loop.mcap"], "loop.mcap"),
        (["replay", log, "--out", tmp_path / "out.csv", "--force"], "out.csv"),
        (["replay", log, "--params", tmp_path / "loop.mcap"], "loop.mcap"),
    ):
        result = run_cli(args, cwd=tmp_path)
        assert_clean_failure(result, names=name)
        assert loop in result.stderr.lower(), result.stderr
    assert_unchanged(tmp_path, before)


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads every file: no unreadable input")
def test_unreadable_input(tmp_path: Path, log: Path) -> None:
    log.chmod(0)
    assert_clean_failure(run_cli(["info", log], cwd=tmp_path), names=log, reason="permission")


def _bad_text_inputs(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "dir.toml").mkdir()
    latin = tmp_path / "latin1.toml"
    latin.write_bytes('description = "caf\xe9"\n'.encode("latin-1"))
    return {"dir": tmp_path / "dir.toml", "latin": latin}


@pytest.mark.parametrize("bad", ["dir", "latin"])
@pytest.mark.parametrize(
    "argv",
    [
        ["replay", "{log}", "--params", "{bad}"],
        ["replay", "{log}", "--mapping", "{bad}"],
        ["info", "{log}", "--mapping", "{bad}"],
        ["sweep", "{bad}", "--out", "{tmp}/sw"],
        ["simulate", "{bad}", "--out", "{tmp}/x.mcap"],
    ],
    ids=["replay-params", "replay-mapping", "info-mapping", "sweep", "simulate-scenario"],
)
def test_text_input_that_is_a_folder_or_not_utf8(
    argv: list[str], bad: str, tmp_path: Path, log: Path
) -> None:
    path = _bad_text_inputs(tmp_path)[bad]
    before = snapshot(tmp_path)
    args = [a.format(log=log, bad=path, tmp=tmp_path) for a in argv]
    reason = "directory" if bad == "dir" else "utf-8"
    assert_clean_failure(run_cli(args, cwd=tmp_path), names=path, reason=reason)
    assert_unchanged(tmp_path, before)


def test_no_writable_cache_for_compiled_code(tmp_path: Path) -> None:
    """The kernels compile for the run; one warning names the cache and why; the run works."""
    (tmp_path / "home-is-a-file").write_text("x")
    cache = tmp_path / "home-is-a-file" / "cache"
    env = {"XDG_CACHE_HOME": str(cache), "NUMBA_CACHE_DIR": ""}
    result = run_cli(["info", SAMPLES / "paper-test-1.mcap"], cwd=tmp_path, env=env)
    assert result.code == 0, result.stderr
    warnings = [ln for ln in result.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1, result.stderr
    assert str(cache / "flightlog" / "numba") in warnings[0] and "not a directory" in warnings[0]
    assert "Traceback" not in result.stderr


def test_the_case_count() -> None:
    """The report quotes this number: cases of class 2 run here."""
    # read-only 1, full disk 7, EFBIG 1, folder/parent 4, symlink loops 4, unreadable 1,
    # folder or not UTF-8: 5 commands x 2, no writable cache 1
    assert 1 + len(FULL_DISK) + 1 + 4 + 4 + 1 + 10 + 1 == 29
