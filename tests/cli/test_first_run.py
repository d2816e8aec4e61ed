"""Issue 11 items 1-2: compiled code cached per user, never in the package; the first-run line."""

from __future__ import annotations

import io
import time
from pathlib import Path

from controller.jit import CacheStatus, cache_directory
from flightlog.progress import COMPILE_TEXT, CompileNotice
from tests.hostile.harness import REPO, run_cli

SAMPLES = REPO / "sample_logs"


def test_cache_directory_follows_the_platform_convention() -> None:
    home = {"HOME": "/home/ann"}
    assert cache_directory(home, "linux") == Path("/home/ann/.cache/flightlog/numba")
    xdg = {**home, "XDG_CACHE_HOME": "/var/cache/ann"}
    assert cache_directory(xdg, "linux") == Path("/var/cache/ann/flightlog/numba")
    relative = {**home, "XDG_CACHE_HOME": "cache"}  # XDG: a relative path is ignored
    assert cache_directory(relative, "linux") == Path("/home/ann/.cache/flightlog/numba")
    assert cache_directory(home, "darwin") == Path("/home/ann/Library/Caches/flightlog/numba")
    win = {"USERPROFILE": "C:/Users/ann", "LOCALAPPDATA": "C:/Users/ann/AppData/Local"}
    assert cache_directory(win, "win32") == Path("C:/Users/ann/AppData/Local/flightlog/Cache/numba")
    assert cache_directory({**xdg, "NUMBA_CACHE_DIR": "/scratch/nb"}, "linux") == Path(
        "/scratch/nb"
    )


def _compiled_files(folder: Path) -> set[Path]:
    return {p for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


def test_a_fresh_user_compiles_into_the_user_cache_once(tmp_path: Path) -> None:
    """Cold cache: one 'compiling' line; the files land in XDG_CACHE_HOME, none in the tree."""
    in_tree = _compiled_files(REPO / "controller") | _compiled_files(REPO / "flightlog")
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg"), "NUMBA_CACHE_DIR": ""}
    first = run_cli(["info", SAMPLES / "paper-test-1.mcap"], cwd=tmp_path, env=env)
    assert first.code == 0, first.stderr
    lines = [ln for ln in first.stderr.splitlines() if ln.startswith("compiling")]
    assert lines == [COMPILE_TEXT], first.stderr
    assert _compiled_files(tmp_path / "xdg" / "flightlog" / "numba")
    assert COMPILE_TEXT not in first.stdout  # stdout stays the result
    after = _compiled_files(REPO / "controller") | _compiled_files(REPO / "flightlog")
    assert after == in_tree  # nothing new beside the sources
    second = run_cli(["info", SAMPLES / "paper-test-1.mcap"], cwd=tmp_path, env=env)
    assert second.code == 0 and "compiling" not in second.stderr, second.stderr


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_notice_spins_on_a_terminal_and_says_how_long() -> None:
    term = _Terminal()
    notice = CompileNotice(term)
    notice.started(CacheStatus(Path("/cache")))
    time.sleep(0.35)
    notice.started(CacheStatus(Path("/cache")))  # nested or later compiles: no second line
    notice.finished(4.25)
    text = term.getvalue()
    frames = [f for f in CompileNotice.FRAMES if f"{COMPILE_TEXT} {f}" in text]
    assert len(frames) >= 2, text  # the spinner turned
    assert text.endswith(f"\r{COMPILE_TEXT}: done in 4.2 s\x1b[K\n")
    assert text.count("\n") == 1


def test_the_notice_is_one_plain_line_elsewhere_with_the_cache_problem_first() -> None:
    pipe = io.StringIO()
    notice = CompileNotice(pipe)
    notice.started(CacheStatus(Path("/ro/cache"), "read-only file system"))
    notice.finished(3.0)
    lines = pipe.getvalue().splitlines()
    assert lines[1] == COMPILE_TEXT and len(lines) == 2
    assert lines[0].startswith("warning: cannot keep compiled kernels in /ro/cache: read-only")


def test_the_cache_folder_follows_every_kernel_source(tmp_path: Path) -> None:
    """numba checks only the defining file's timestamp; the folder key covers the callees."""
    from controller.jit import CACHE, sources_digest

    assert CACHE.path.name == sources_digest() and CACHE.path.parent == cache_directory()
    for rel in ("controller/a.py", "plant/dynamics.py", "sim/kernel.py", "flightlog/frames.py"):
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
    (tmp_path / "controller/a.py").write_text("x = 1\n")
    (tmp_path / "plant/dynamics.py").write_text("def f(): return 1\n")
    (tmp_path / "sim/kernel.py").write_text("from plant.dynamics import f\n")
    (tmp_path / "flightlog/frames.py").write_text("from controller.jit import jit\n")
    (tmp_path / "flightlog/report.py").write_text("y = 2\n")
    before = sources_digest(tmp_path)
    (tmp_path / "flightlog/report.py").write_text("y = 3\n")  # no kernel there: same cache
    assert sources_digest(tmp_path) == before
    (tmp_path / "plant/dynamics.py").write_text("def f(): return 2\n")  # a callee changed
    changed = sources_digest(tmp_path)
    assert changed != before
    (tmp_path / "flightlog/frames.py").write_text("from controller.jit import jit  # v2\n")
    assert sources_digest(tmp_path) not in (before, changed)
