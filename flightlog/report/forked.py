"""Writers run in forked child processes: forking them, and what they sent back."""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection

_LOCK = threading.Lock()
_depth = 0
"""How many :func:`frozen` blocks are open in this process."""
_unfreeze = False
"""Whether the outermost open block unfreezes on leaving (the caller had frozen nothing)."""


@contextmanager
def frozen() -> Iterator[None]:
    """Inside, the garbage collector skips what existed on entry, here and in forks.

    A report is written by a process that holds some 200 k objects from its imports
    (numba, pandas, matplotlib) and the replay; every full collection while the
    figures are drawn would traverse them all again (0.2-0.4 s each on a 2-core
    machine).  :func:`gc.freeze` moves them out of the collections, and a child forked
    inside inherits them frozen, so its collections neither traverse them nor copy
    their pages (what Python's documentation advises before a fork).

    Each block first collects what is not frozen yet (the outermost, the caller's
    objects; an inner one, before a fork, what was made since), so that no garbage is
    frozen with the rest and never freed (a batch of reports in one process, a
    notebook).  Leaving the outermost block unfreezes everything, unless the caller
    had frozen objects itself (:func:`cli.common.loading`): then what was frozen stays
    frozen.  Safe to enter from several threads; the freezing is the process's.
    """
    global _depth, _unfreeze
    with _LOCK:
        if _depth == 0:
            _unfreeze = gc.get_freeze_count() == 0
        _depth += 1
        gc.collect()  # only what is not frozen: the frozen objects are not traversed
        gc.freeze()
    try:
        yield
    finally:
        with _LOCK:
            _depth -= 1
            if _depth == 0 and _unfreeze:
                gc.unfreeze()


def freeze_child_imports() -> None:
    """In a forked child, after its own imports: freeze them too (the child ends soon)."""
    gc.freeze()


def child_result(conn: Connection, proc: mp.process.BaseProcess) -> str | None:
    """What a forked writer sent back (None: done, else its error's text), once it ended.

    A writer interrupted (Ctrl-C reaches the whole process group) raises
    :class:`KeyboardInterrupt` here: the command was interrupted, no output failed.
    """
    try:
        message: str | None = conn.recv()
    except EOFError:
        message = "the process writing it ended without a word"
    proc.join()
    conn.close()
    if message is not None and message.startswith(f"{KeyboardInterrupt.__name__}:"):
        raise KeyboardInterrupt
    return message


def end_child(conn: Connection, proc: mp.process.BaseProcess) -> None:
    """End a forked writer whose work is no longer wanted (the command failed meanwhile)."""
    proc.terminate()
    proc.join()
    conn.close()


def runnable_elsewhere() -> float:
    """How many threads want a core now besides this process and its children.

    Linux: the instantaneous count of runnable threads (``/proc/loadavg``) less this
    thread and the children running now (the interactive page's writer, the rerun
    recording).  Not the 1-minute load average: that still counts a command that ended
    seconds ago (the previous replay of a batch of commands), and would keep this one
    on one core.  Elsewhere: the 1-minute load average less this process, or 0.
    """
    try:
        with open("/proc/loadavg", encoding="ascii") as f:
            running = int(f.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else 1.0
        return max(0.0, load - 1.0)
    ours = 1 + sum(_running(p.pid) for p in mp.active_children())
    return float(max(0, running - ours))


def _running(pid: int | None) -> bool:
    """Whether process ``pid`` is running or runnable now (state R in ``/proc``)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as f:
            return f.read().rpartition(")")[2].split()[0] == "R"
    except (OSError, IndexError):
        return False
