"""``flightlog cache info|clean`` and the pruning of stale digest folders (issue 26).

Each case lays out a cache folder by hand (digest folders of numba files with chosen
modification times, plus folders that are not flightlog's), runs the real command in a
fresh interpreter with ``XDG_CACHE_HOME`` pointing there, and checks which folders are
left: the expected set is worked out here from the times the test chose.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from controller import kernel_cache
from controller.kernel_cache import GRACE, KEEP_STALE, MARKER
from tests.hostile.harness import run_cli

DAY = 24 * 3600.0


def _folder(root: Path, digest: str, age: float, files: int = 3, size: int = 1000) -> Path:
    """A digest folder as numba leaves it, last used ``age`` seconds ago."""
    d = root / digest
    sub = d / "controller_0123"
    sub.mkdir(parents=True)
    t = time.time() - age
    for k in range(files):
        for ext in (".nbi", ".nbc"):
            p = sub / f"core.fn{k}-1.py311{ext}"
            p.write_bytes(b"\0" * size)
            os.utime(p, (t, t))
    (d / MARKER).touch()
    os.utime(d / MARKER, (t, t))
    return d


def _env(tmp_path: Path) -> dict[str, str]:
    return {"XDG_CACHE_HOME": str(tmp_path / "xdg"), "NUMBA_CACHE_DIR": ""}


def _root(tmp_path: Path) -> Path:
    root = tmp_path / "xdg" / "flightlog" / "numba"
    root.mkdir(parents=True, exist_ok=True)
    return root


def _info(tmp_path: Path) -> dict:
    result = run_cli(["cache", "info", "--json"], cwd=tmp_path, env=_env(tmp_path))
    assert result.code == 0, result.stderr
    out: dict = json.loads(result.stdout)
    return out


def test_info_lists_the_current_and_the_stale_folders(tmp_path: Path) -> None:
    root = _root(tmp_path)
    _folder(root, "00000000000000a1", age=60.0, files=2, size=500)
    doc = _info(tmp_path)
    assert doc["root"] == str(root) and doc["enabled"]
    current = Path(doc["current"])
    assert current.parent == root and (current / MARKER).is_file()  # marked as used now
    stale = [f for f in doc["folders"] if not f["current"]]
    assert [(f["digest"], f["files"], f["bytes"]) for f in stale] == [("00000000000000a1", 4, 2000)]
    text = run_cli(["cache", "info"], cwd=tmp_path, env=_env(tmp_path))
    assert text.code == 0 and "00000000000000a1  stale" in text.stdout
    assert f"compiled kernels are cached in {current}" in text.stdout


def test_stale_folders_are_pruned_past_a_few(tmp_path: Path) -> None:
    """Seven stale folders: the KEEP_STALE most recent stay, and so does any used within
    GRACE; the others go.  A folder holding a file numba did not write, a folder with
    another name and a symlink are never touched."""
    root = _root(tmp_path)
    minute = 60.0
    used = [5 * minute, 10 * minute, 3 * DAY, 2 * DAY, 20 * minute, 4 * DAY, 9 * minute]
    ages = {f"{k:016x}": age for k, age in enumerate(used)}
    for digest, age in ages.items():
        _folder(root, digest, age)
    foreign = _folder(root, "ffffffffffffffff", age=9 * DAY)
    (foreign / "notes.txt").write_text("mine")
    other = root / "not-a-digest"
    other.mkdir()
    (root / "eeeeeeeeeeeeeeee").symlink_to(other)
    by_use = sorted(ages, key=lambda d: ages[d])
    keep = set(by_use[:KEEP_STALE]) | {d for d, a in ages.items() if a <= GRACE}
    assert len(keep) < len(ages)  # the case prunes something
    doc = _info(tmp_path)  # any run prunes (controller.jit, once per process)
    left = {p.name for p in root.iterdir()}
    current = Path(doc["current"]).name
    assert left == keep | {current, "ffffffffffffffff", "not-a-digest", "eeeeeeeeeeeeeeee"}
    assert (foreign / "notes.txt").read_text() == "mine"


def test_clean_removes_every_stale_folder(tmp_path: Path) -> None:
    root = _root(tmp_path)
    a = _folder(root, "00000000000000a1", age=60.0, files=2, size=500)
    b = _folder(root, "00000000000000b2", age=120.0, files=1, size=1000)
    foreign = root / "00000000000000c3"
    foreign.mkdir()
    (foreign / "data.csv").write_text("t\n")
    result = run_cli(["cache", "clean"], cwd=tmp_path, env=_env(tmp_path))
    assert result.code == 0, result.stderr
    assert not a.exists() and not b.exists() and foreign.is_dir()
    assert "freed 0.0 MB" in result.stdout  # 4000 B
    assert f"removed {a} (0.0 MB)" in result.stdout
    current = Path(_info(tmp_path)["current"])
    assert {p.name for p in root.iterdir()} == {current.name, foreign.name}


def test_cache_without_an_action_is_a_usage_error(tmp_path: Path) -> None:
    result = run_cli(["cache"], cwd=tmp_path, env=_env(tmp_path))
    assert result.code == 2 and "Traceback" not in result.stderr
    assert "info" in run_cli(["cache", "--help"], cwd=tmp_path).stdout


def test_folders_used_within_the_grace_are_not_scanned(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Many folders all used today: nothing can go, and no folder's files are read."""
    root = _root(tmp_path)
    for k in range(KEEP_STALE + 4):
        _folder(root, f"{k:016x}", age=GRACE / 2)
    scanned: list[Path] = []
    monkeypatch.setattr(kernel_cache, "_ours", lambda folder: scanned.append(folder))
    current = _folder(root, "00000000000000cc", age=0.0)
    assert kernel_cache.prune(root, current) == [] and scanned == []
    old = _folder(root, "00000000000000dd", age=GRACE * 2)  # one may be stale: now a scan
    os.remove(old / MARKER)  # and without a marker only its files tell its age
    assert kernel_cache.prune(root, current) == [] and len(scanned) == KEEP_STALE + 6
