"""One way to test a hostile input: run the real command, then check the promise.

The promise (issue 12): one clear line on stderr naming the file and the reason,
a non-zero exit, no traceback, no hang; nothing written next to or over an
input; no stray files.  Every test of a damaged file, an odd path or an OS
error goes through :func:`run_cli` and :func:`assert_clean_failure`::

    before = snapshot(tmp_path)
    result = run_cli(["info", str(bad)], cwd=tmp_path)
    assert_clean_failure(result, names=bad)
    assert_unchanged(tmp_path, before, allowed=[])

The command runs in a fresh interpreter (``python -m cli.main``) with a wall
clock limit and an address-space limit, so a hang or a runaway allocation is a
failure, not a stuck suite.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import resource
import subprocess
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

DEFAULT_TIMEOUT = 120.0
"""[s] wall-clock limit of one command (numba's first compile included)."""

DEFAULT_MEMORY = 4 << 30
"""[B] address-space limit of one command (numba and numpy need ~1.5 GiB of it)."""


@dataclass(frozen=True)
class CliResult:
    """What one command did."""

    args: tuple[str, ...]
    code: int
    stdout: str
    stderr: str
    seconds: float

    def lines(self) -> list[str]:
        """Non-empty stderr lines, excluding progress and compile notices."""
        return [
            ln
            for ln in self.stderr.splitlines()
            if ln.strip() and not ln.startswith(("compiling", "warning:"))
        ]


def run_cli(
    args: Sequence[str | os.PathLike[str]],
    *,
    cwd: Path | None = None,
    timeout: float = DEFAULT_TIMEOUT,
    memory: int = DEFAULT_MEMORY,
    env: dict[str, str] | None = None,
    stdin: str | None = None,
    fsize: int | None = None,
) -> CliResult:
    """Run ``flightlog ARGS`` in a fresh interpreter with time and memory limits.

    ``fsize``: the largest file [B] the command may write (``RLIMIT_FSIZE``;
    past it a write fails with ``EFBIG``, as a full disk fails with ``ENOSPC``).
    """

    def limit() -> None:  # in the child, before exec
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    full_env = {**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"}
    full_env.update(env or {})
    argv = [sys.executable, "-m", "cli.main", *map(str, args)]
    start = time.monotonic()
    proc = subprocess.run(
        argv,
        cwd=cwd,
        env=full_env,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=limit,
        check=False,
    )
    return CliResult(
        tuple(map(str, args)), proc.returncode, proc.stdout, proc.stderr, time.monotonic() - start
    )


def assert_clean_failure(
    result: CliResult, names: str | os.PathLike[str] | None = None, reason: str | None = None
) -> None:
    """Non-zero exit, no traceback, one error line, naming ``names`` (and ``reason``) if given."""
    detail = (
        f"{result.args}: exit {result.code}\nstdout:\n{result.stdout}\nstderr:\n{result.stderr}"
    )
    assert result.code != 0, f"expected a failure: {detail}"
    assert "Traceback" not in result.stderr + result.stdout, f"traceback: {detail}"
    lines = result.lines()
    assert len(lines) == 1, f"expected one error line, got {len(lines)}: {detail}"
    if names is not None:
        name = Path(names).name
        assert name in lines[0], f"the error does not name {name!r}: {detail}"
    if reason is not None:
        assert reason.lower() in lines[0].lower(), f"the error does not say {reason!r}: {detail}"


def snapshot(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 (or ``dir``/``link``/``other``) of everything under ``folder``."""
    out: dict[str, str] = {}
    for p in sorted(folder.rglob("*")):
        rel = str(p.relative_to(folder))
        if p.is_symlink():
            out[rel] = "link"
        elif p.is_dir():
            out[rel] = "dir"
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
        else:
            out[rel] = "other"
    return out


def assert_unchanged(
    folder: Path, before: dict[str, str], allowed: Iterable[str | os.PathLike[str]] = ()
) -> None:
    """Nothing under ``folder`` changed, appeared or vanished, except the ``allowed`` outputs."""
    keep = {str(Path(a)) for a in allowed}
    after = snapshot(folder)

    def outside(rel: str) -> bool:
        return not any(rel == k or rel.startswith(k + os.sep) for k in keep)

    changed = sorted(
        rel
        for rel in set(before) | set(after)
        if outside(rel) and before.get(rel) != after.get(rel)
    )
    assert changed == [], f"changed, created or removed under {folder}: {changed}"


@contextlib.contextmanager
def tmpfs(where: Path, size: str = "256k", read_only: bool = False) -> Iterator[Path]:
    """A small tmpfs mounted at ``where`` (a full disk, or a read-only file system).

    Needs the right to mount (root, as in CI); skips the test, saying why, without it.
    """
    import pytest

    where.mkdir(parents=True, exist_ok=True)
    opts = f"size={size}" + (",ro" if read_only else "")
    proc = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", opts, "flightlog-test", str(where)],
        capture_output=True,
        text=True,
        check=False,
    )
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({proc.stderr.strip() or 'not permitted'})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True, check=False)


def fill(folder: Path, leave: int = 8192) -> None:
    """Fill the file system of ``folder`` until about ``leave`` bytes are free."""
    block = b"\0" * 4096
    with open(folder / "filler.bin", "wb") as fh:
        try:
            while os.statvfs(folder).f_bavail * os.statvfs(folder).f_frsize > leave:
                fh.write(block)
                fh.flush()
        except OSError:
            pass
