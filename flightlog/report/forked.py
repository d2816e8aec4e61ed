"""Writers run in forked child processes: forking them, and what they sent back."""

from __future__ import annotations

import gc
import multiprocessing as mp
from collections.abc import Iterator
from contextlib import contextmanager
from multiprocessing.connection import Connection

_OUTER: list[bool] = []
"""Per open :func:`frozen` block, outermost first: whether it unfreezes on leaving."""


@contextmanager
def frozen() -> Iterator[None]:
    """Inside: the garbage collector traverses only objects made inside, here and in forks.

    A report is written by a process that holds some 200 k objects from its imports
    (numba, pandas, matplotlib) and the replay; each full collection while the figures
    are drawn would traverse them all again (0.2-0.4 s a time on this 2-core machine).
    :func:`gc.freeze` moves them out of the collections, and a child forked inside
    inherits them frozen, so that its collections neither traverse them nor copy
    their pages (what Python's documentation advises before a fork).  On leaving
    the outermost block they are unfrozen, so nothing of the caller's is kept from
    collection longer than the block, unless the caller had frozen objects itself
    (then what is frozen stays so, as the caller chose).  What the block makes is
    collected as it would be otherwise, except that an inner block (a fork's) freezes
    what was made before it until the outermost one ends.
    """
    _OUTER.append(not _OUTER and gc.get_freeze_count() == 0)
    gc.freeze()  # again in an inner block: what was made since, before its fork
    try:
        yield
    finally:
        if _OUTER.pop():
            gc.unfreeze()


def loaded() -> None:
    """In a forked child, after its own imports: freeze them too (the child ends soon)."""
    gc.freeze()


def child_result(conn: Connection, proc: mp.process.BaseProcess) -> str | None:
    """What a forked writer sent back (None: done, else its error's text), once it ended."""
    try:
        message: str | None = conn.recv()
    except EOFError:
        message = "the process writing it ended without a word"
    proc.join()
    conn.close()
    return message
