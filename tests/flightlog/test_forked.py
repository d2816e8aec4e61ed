"""The collector while a report is written (:func:`flightlog.report.forked.frozen`) and
while a command loads its libraries (:func:`cli.common.loading`).

Issue 27: full collections traversed the 200 k objects of the imports again and again
while the figures and the interactive page were drawn (about 1 s of CPU of the
README's replay).  Frozen, they are skipped; these tests pin what may not change with
it: nothing of the caller's stays frozen, what a block makes is still collected, a
child forked inside inherits the objects frozen, and ``loading`` restores the state
it found.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import weakref
from collections.abc import Iterator

import pytest

from cli.common import loading
from flightlog.report import forked
from flightlog.report.forked import frozen

fork_only = pytest.mark.skipif(
    "fork" not in mp.get_all_start_methods(), reason="fork is not available on this platform"
)


class _Node:
    """An object in a reference cycle: freed only by the collector."""

    def __init__(self) -> None:
        self.me = self


@pytest.fixture(autouse=True)
def _nothing_frozen() -> Iterator[None]:
    """Each test starts and ends with nothing frozen (as a fresh process); what the test
    process had frozen (``tests/conftest.py``) is frozen again after."""
    was = gc.get_freeze_count()
    gc.unfreeze()
    yield
    assert forked._OUTER == []
    gc.unfreeze()
    if was:
        gc.freeze()


def test_the_callers_objects_are_frozen_inside_and_unfrozen_after() -> None:
    before = _Node()
    ref = weakref.ref(before)
    del before
    with frozen():
        assert gc.get_freeze_count() > 0
        gc.collect()
        assert ref() is not None  # frozen: the collector does not reach the cycle
    assert gc.get_freeze_count() == 0
    gc.collect()
    assert ref() is None  # after the block it is collected as before


def test_what_the_block_makes_is_collected_inside_it() -> None:
    with frozen():
        inside = _Node()
        ref = weakref.ref(inside)
        del inside
        gc.collect()
        assert ref() is None


def test_only_the_outermost_block_unfreezes() -> None:
    with frozen():
        made = _Node()
        with frozen():  # freezes `made` too (before an inner fork), and leaves it so
            pass
        ref = weakref.ref(made)
        del made
        gc.collect()
        assert ref() is not None
    assert gc.get_freeze_count() == 0
    gc.collect()
    assert ref() is None


def test_a_callers_own_freeze_is_kept() -> None:
    gc.freeze()
    with frozen():
        pass
    assert gc.get_freeze_count() > 0


def test_the_block_unfreezes_when_it_raises() -> None:
    with pytest.raises(RuntimeError), frozen():
        raise RuntimeError("drawing failed")
    assert gc.get_freeze_count() == 0


def _freeze_count(conn: object) -> None:
    conn.send(gc.get_freeze_count())  # type: ignore[attr-defined]
    conn.close()  # type: ignore[attr-defined]


@fork_only
def test_a_child_forked_inside_inherits_the_objects_frozen() -> None:
    ctx = mp.get_context("fork")
    counts = []
    for block in (False, True):
        parent, child = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_freeze_count, args=(child,))
        if block:
            with frozen():
                proc.start()
        else:
            proc.start()
        child.close()
        counts.append(parent.recv())
        proc.join()
    assert counts[0] == 0
    assert counts[1] > 1000  # at least this module's and pytest's objects


def test_loading_freezes_what_it_imports_and_restores_the_collector() -> None:
    for enabled in (True, False):
        (gc.enable if enabled else gc.disable)()
        try:
            with loading():
                assert not gc.isenabled()
                kept = _Node()
            assert gc.isenabled() is enabled
            assert gc.get_freeze_count() > 0
            ref = weakref.ref(kept)
            del kept
            gc.collect()
            assert ref() is not None  # frozen for the rest of the command
        finally:
            gc.enable()
            gc.unfreeze()
            gc.collect()
