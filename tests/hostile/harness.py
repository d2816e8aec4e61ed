"""One way to test a hostile input: run the real command, then check the promise.

The promise (issue 12): one clear line on stderr naming the file and the reason,
a non-zero exit, no traceback, no hang; nothing written next to or over an
input; no stray files.  Every test of a damaged file, an odd path or an OS
error goes through :func:`run_cli` and :func:`assert_clean_failure`::

    before = snapshot(tmp_path)
    result = run_cli(["info", str(bad)], cwd=tmp_path)
    assert_clean_failure(result, names=bad)
    assert_unchanged(tmp_path, before, allowed=[])

The command runs in a process of its own with a wall clock limit and an
address-space limit, so a hang or a runaway allocation is a failure, not a stuck
suite: a child forked from an interpreter that has already imported flightlog
(:mod:`tests.hostile.zygote`, one per test process: a fresh ``python -m cli.main``
spends 2 s of CPU on imports), or a fresh interpreter where the command's
environment differs from that one's (``env=``: what is read at import must be read
anew) or ``FLIGHTLOG_TEST_FRESH=1`` is set.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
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

    full_env = _base_env()
    full_env.update(env or {})
    start = time.monotonic()
    server = _fork_server(full_env)
    if server is not None:
        code, out, err = server.run(list(map(str, args)), cwd, timeout, memory, fsize, stdin)
        return CliResult(tuple(map(str, args)), code, out, err, time.monotonic() - start)
    argv = [sys.executable, "-m", "cli.main", *map(str, args)]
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


def _base_env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO), "COLUMNS": "200"}


class ForkServer:
    """The client of one :mod:`tests.hostile.zygote` process (started in environment ``env``)."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.owner = os.getpid()
        mine, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "tests.hostile.zygote", str(theirs.fileno())],
            pass_fds=[theirs.fileno()],
            cwd=REPO,
            env=env,
            stdin=subprocess.DEVNULL,
        )
        theirs.close()
        self.sock = mine
        self.sock.settimeout(DEFAULT_TIMEOUT)
        ready = self.sock.recv(4096)
        if not ready:
            raise RuntimeError("the fork server exited before it was ready")
        self.sock.settimeout(None)

    def run(
        self,
        argv: list[str],
        cwd: Path | None,
        timeout: float,
        memory: int,
        fsize: int | None,
        stdin: str | None,
    ) -> tuple[int, str, str]:
        """Run ``flightlog ARGV`` in a forked child: (exit code, stdout, stderr); raises
        :class:`subprocess.TimeoutExpired` past ``timeout`` (the child killed), as
        ``subprocess.run`` does."""
        in_r, in_w = os.pipe()
        out_r, out_w = os.pipe()
        err_r, err_w = os.pipe()
        cwd_text = None if cwd is None else os.fspath(cwd)
        request = {"argv": argv, "cwd": cwd_text, "memory": memory, "fsize": fsize}
        try:
            socket.send_fds(self.sock, [json.dumps(request).encode()], [in_r, out_w, err_w])
        finally:
            for fd in (in_r, out_w, err_w):
                os.close(fd)
        pid = int(json.loads(self.sock.recv(4096))["pid"])
        chunks: dict[int, list[bytes]] = {out_r: [], err_r: []}

        def drain(fd: int) -> None:
            with open(fd, "rb", closefd=True) as fh:
                while block := fh.read1(1 << 16):
                    chunks[fd].append(block)

        def feed() -> None:
            with open(in_w, "wb", buffering=0) as fh, contextlib.suppress(BrokenPipeError):
                fh.write((stdin or "").encode())

        threads = [threading.Thread(target=drain, args=(fd,), daemon=True) for fd in chunks]
        threads.append(threading.Thread(target=feed, daemon=True))
        for th in threads:
            th.start()
        self.sock.settimeout(timeout)
        try:
            reply = self.sock.recv(4096)
        except TimeoutError:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            self.sock.settimeout(None)
            self.sock.recv(4096)
            for th in threads:
                th.join()
            out, err = (b"".join(chunks[fd]).decode(errors="replace") for fd in (out_r, err_r))
            raise subprocess.TimeoutExpired(argv, timeout, out, err) from None
        finally:
            self.sock.settimeout(None)
        for th in threads:
            th.join()
        out, err = (b"".join(chunks[fd]).decode(errors="replace") for fd in (out_r, err_r))
        return int(json.loads(reply)["code"]), out, err

    def close(self) -> None:
        self.sock.close()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


_SERVER: list[ForkServer] = []


def _fork_server(env: dict[str, str]) -> ForkServer | None:
    """This process's fork server, when a command in ``env`` may use it (else None)."""
    if os.environ.get("FLIGHTLOG_TEST_FRESH") == "1" or env != _base_env():
        return None
    if _SERVER and (_SERVER[0].owner != os.getpid() or _SERVER[0].env != env):
        stale = _SERVER.pop()  # a forked copy of the list, or the environment moved on
        if stale.owner == os.getpid():
            stale.close()
    if not _SERVER or _SERVER[0].proc.poll() is not None:
        _SERVER[:] = [ForkServer(env)]
        import atexit

        atexit.register(_SERVER[0].close)
    return _SERVER[0]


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
