"""The collector while a report is written (:func:`flightlog.report.forked.frozen`) and
while a command loads its libraries (:func:`cli.common.loading`).

Issue 27: full collections traversed the 200 k objects of the imports again and again
while the figures and the interactive page were drawn (about 1 s of CPU of the
README's replay).  Frozen, they are skipped; these tests pin what may not change with
it: garbage is still freed (also over many reports in one process, with the caller's
objects frozen or not), nothing of the caller's stays frozen unless the caller froze
it, a child forked inside (the figure workers) inherits the objects frozen, and
``loading`` restores the state it found.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import weakref
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from cli.common import loading
from flightlog.log.synthetic import synthetic_throw
from flightlog.report import Run, build, forked
from flightlog.report.forked import frozen
from flightlog.run.replay import replay

fork_only = pytest.mark.skipif(
    "fork" not in mp.get_all_start_methods(), reason="fork is not available on this platform"
)


class _Node:
    """An object in a reference cycle: freed only by the collector."""

    def __init__(self) -> None:
        self.me = self


def _garbage() -> weakref.ref[_Node]:
    """A reference cycle no one holds; a weak reference tells when it is freed."""
    return weakref.ref(_Node())


@pytest.fixture(autouse=True)
def _nothing_frozen() -> Iterator[None]:
    """Each test starts and ends with nothing frozen (as a fresh process); what the test
    process had frozen (``tests/conftest.py``) is frozen again after, without the
    test's garbage."""
    was = gc.get_freeze_count()
    gc.unfreeze()
    yield
    assert forked._depth == 0
    gc.unfreeze()
    gc.collect()
    if was:
        gc.freeze()


def test_objects_alive_on_entry_are_frozen_inside_and_unfrozen_after() -> None:
    kept = _Node()
    with frozen():
        assert gc.get_freeze_count() > 0
        assert not gc.is_finalized(kept) and kept.me is kept
    assert gc.get_freeze_count() == 0


def test_the_callers_garbage_is_freed_on_entry_not_frozen() -> None:
    ref = _garbage()
    with frozen():
        assert ref() is None


def test_what_the_block_makes_is_collected_inside_it() -> None:
    with frozen():
        ref = _garbage()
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


@pytest.mark.parametrize("caller_froze", [False, True], ids=["notebook", "command"])
def test_many_blocks_in_one_process_leave_no_garbage_behind(caller_froze: bool) -> None:
    """A batch of reports (the command's objects frozen by ``loading``) or a notebook:
    the cycles each report and each replay between them leave are all freed."""
    if caller_froze:
        gc.freeze()
    refs = []
    for _ in range(5):
        refs.append(_garbage())  # the replay between two reports
        with frozen():
            refs.append(_garbage())  # the report's own
            with frozen():  # a fork's
                pass
    with frozen():
        pass
    assert gc.get_freeze_count() > 0 if caller_froze else gc.get_freeze_count() == 0
    assert [r() for r in refs] == [None] * len(refs)


def test_a_callers_own_freeze_is_kept() -> None:
    gc.freeze()
    with frozen():
        pass
    assert gc.get_freeze_count() > 0


def test_the_block_unfreezes_when_it_raises() -> None:
    with pytest.raises(RuntimeError), frozen():
        raise RuntimeError("drawing failed")
    assert gc.get_freeze_count() == 0 and forked._depth == 0


def _freeze_count(conn: Any) -> None:
    conn.send(gc.get_freeze_count())
    conn.close()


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


@fork_only
def test_a_report_is_prepared_and_drawn_with_the_callers_objects_frozen(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``write_report``: its preparation in this process and each figure in a forked
    worker see the objects frozen; afterwards nothing is."""
    path = tmp_path / "throw.csv"
    synthetic_throw(rate=500.0, t_hover=1.0).to_csv(path, index=False)
    trace = replay(path).trace
    seen: dict[str, int] = {}
    prepare, render = build.prepare, build._render

    def counted_prepare(ctx: Any) -> None:
        seen["prepare"] = gc.get_freeze_count()
        prepare(ctx)

    def counted_render(spec: Any, *args: Any) -> tuple[Any, float]:
        entry, _ = render(spec, *args)
        return entry, float(gc.get_freeze_count())  # the worker's count, as its "time"

    monkeypatch.setattr(build, "prepare", counted_prepare)
    monkeypatch.setattr(build, "_render", counted_render)
    result = build.write_report([Run("throw", trace)], tmp_path / "report", workers=2)
    assert seen["prepare"] > 1000
    assert result.timings and min(result.timings.values()) > 1000
    assert gc.get_freeze_count() == 0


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


@pytest.mark.skipif(not Path("/proc/loadavg").is_file(), reason="needs Linux's /proc")
def test_threads_wanting_a_core_are_counted_now_and_this_processs_children_are_not() -> None:
    """The figure workers' count reads who wants a core now (issue 27: the 1-minute
    load average still counted the previous command of a batch and kept the next one
    on one core)."""
    import subprocess
    import sys
    import time

    spin = [sys.executable, "-c", "while True: pass"]
    others = [subprocess.Popen(spin) for _ in range(2)]
    try:
        time.sleep(0.3)
        assert all(forked._running(p.pid) for p in others)
        assert forked.runnable_elsewhere() >= 2
    finally:
        for p in others:
            p.kill()
            p.wait()
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        deadline = time.monotonic() + 30.0  # its interpreter starts (running) first
        while forked._running(sleeper.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not forked._running(sleeper.pid)
    finally:
        sleeper.kill()
        sleeper.wait()


@fork_only
def test_figure_workers_take_the_cores_no_one_else_wants(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import os

    from flightlog.report.context import ReportContext

    path = tmp_path / "throw.csv"
    synthetic_throw(rate=500.0, t_hover=1.0).to_csv(path, index=False)
    ctx = ReportContext((Run("throw", replay(path).trace),))
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(build.threading, "active_count", lambda: 1)  # an earlier test's thread
    for elsewhere, workers in ((0.0, 2), (1.0, 1), (3.0, 1)):
        monkeypatch.setattr(build, "runnable_elsewhere", lambda e=elsewhere: e)
        assert build._workers(ctx, 10) == workers
