"""One writer per output: a run claims each output before any work, a second run is refused.

Two ``flightlog replay ... --report D`` started together both found ``D`` free,
both wrote it, both said "report written" and one report was silently lost.  Now
:func:`flightlog.fileio.check_outputs` claims every output it admits: a claim is a
small file beside the output, ``.NAME.claim-flightlog``, made with an atomic
``link`` (it either appears with this process's id in it or not at all).  A run
that finds another live process's claim stops with one line naming it; a claim
whose process is gone (a killed run) is taken over.  Claims are released when the
output has been published (:func:`release`) and at the latest when the process
exits.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import tempfile
from pathlib import Path

from flightlog.errors import OutputError

SUFFIX = ".claim-flightlog"
"""A claim's name: ``.NAME`` of the output plus this, in the output's folder."""

_held: dict[Path, Path] = {}
"""Output (resolved) -> its claim file, for the claims this process holds."""


def alive(pid: int) -> bool:
    """True when a process ``pid`` exists (this one, or another user's)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # someone else's process
        return True
    return True


def _claim_file(target: Path) -> Path:
    """Where the claim of ``target`` lives: beside it, or in its nearest existing ancestor."""
    parent, parts = target.parent, [target.name]
    while not parent.is_dir() and parent != parent.parent:
        parts.insert(0, parent.name)
        parent = parent.parent
    return parent / f".{'__'.join(parts)}{SUFFIX}"


def _owner(claim: Path) -> int | None:
    """The pid in a claim file (None: unreadable or empty)."""
    try:
        text = claim.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def _link_new(claim: Path) -> bool:
    """Make ``claim`` holding this pid, atomically; False when it already exists."""
    fd, tmp = tempfile.mkstemp(prefix=".claim-", dir=claim.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
        os.link(tmp, claim)
    except FileExistsError:
        return False
    finally:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
    return True


def claim(path: Path, flag: str) -> None:
    """Claim ``path`` for this process, or raise :class:`OutputError` naming the other run."""
    target = path.resolve()
    if target in _held:
        return
    where = _claim_file(target)
    for _ in range(3):
        try:
            if _link_new(where):
                _held[target] = where
                return
        except OSError as err:
            raise OutputError(path, f"cannot claim it for writing: {err.strerror or err}") from err
        pid = _owner(where)
        if pid == os.getpid():
            _held[target] = where
            return
        if pid is None or alive(pid):
            who = "another flightlog run" + ("" if pid is None else f" (process {pid})")
            raise OutputError(
                path,
                f"{who} is writing this {flag} output now; wait for it to finish or name "
                "another output",
            )
        with contextlib.suppress(OSError):  # a killed run's claim
            where.unlink()
    raise OutputError(path, "could not claim it for writing (claims keep changing)")


def release(path: Path) -> None:
    """Give up this process's claim of ``path`` (nothing when it holds none)."""
    try:
        target = path.resolve()
    except (OSError, RuntimeError):
        return
    where = _held.pop(target, None)
    if where is not None and _owner(where) == os.getpid():
        with contextlib.suppress(OSError):
            where.unlink()


@atexit.register
def release_all() -> None:
    """Give up every claim this process holds (a command's end; the process's exit)."""
    for target in list(_held):
        release(target)
