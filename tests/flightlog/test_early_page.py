"""The interactive page's early writer (:func:`flightlog.report.interactive.job.start_early`).

Issue 27: ``flightlog replay LOG --report DIR`` starts the page's writer before it reads
the log, so that bokeh's import runs on the other core during the replay; the report
then sends it the runs.  These tests pin that the page it writes is the page written
without it, that the writer started early is the one that writes it, that runs too
long to send, a writer that died and a command that ends without a report all still
end well (the page written the usual way, no process left behind).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import re
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from flightlog.log.synthetic import synthetic_throw
from flightlog.report import Run, write_report
from flightlog.report.context import ReportContext
from flightlog.report.interactive import job
from flightlog.report.interactive.render import render_interactive
from flightlog.run.replay import replay

pytestmark = pytest.mark.skipif(
    "fork" not in mp.get_all_start_methods(), reason="fork is not available on this platform"
)


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=400.0).to_csv(path, index=False)
    return Run("throw", replay(path).trace)


REAL_CAN_FORK = job._can_fork


@pytest.fixture(autouse=True)
def _pid_stamped(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """Each page's writer leaves its process id beside the page (``writer.pid``); no early
    writer is left over by a test.  A thread an earlier test of this process left running
    (the suite's processes run many) does not keep these tests from forking."""
    write = job._write
    monkeypatch.setattr(job, "_can_fork", lambda: True)

    def stamped(ctx: ReportContext, directory: Path, title: str) -> Path:
        (directory / "writer.pid").write_text(str(os.getpid()))
        return write(ctx, directory, title)

    monkeypatch.setattr(job, "_write", stamped)
    yield
    job.cancel_early()


def _masked(page: str) -> str:
    """The page without what differs from one process to the next: bokeh's element ids
    (uuid4) and model ids (a per-process counter)."""
    page = re.sub(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}", "U", page)
    return re.sub(r"\bp\d{4,}\b", "P", page)


def _writer(report: Path) -> int:
    return int((report / "writer.pid").read_text())


def test_the_writer_started_early_writes_the_page_without_it(tmp_path: Path, run: Run) -> None:
    job.start_early()
    early = job._early
    assert early is not None and early.proc.is_alive()
    result = write_report([run], tmp_path / "r")
    assert job._early is None  # taken
    assert _writer(result.directory) == early.proc.pid != os.getpid()
    early.proc.join(timeout=10)
    assert early.proc.exitcode == 0
    page = (result.directory / "interactive.html").read_text(encoding="utf-8")
    title = result.index.read_text(encoding="utf-8").split("<title>")[1].split("</title>")[0]
    assert _masked(page) == _masked(render_interactive(ReportContext((run,)), title))


def test_runs_too_long_to_send_send_it_away_and_are_written_as_before(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(job, "EARLY_MAX_TICKS", len(run.trace) - 1)
    job.start_early()
    early = job._early
    assert early is not None
    result = write_report([run], tmp_path / "r")
    assert not early.proc.is_alive() and job._early is None  # ended, before the page
    writer = _writer(result.directory)
    assert writer != early.proc.pid  # the usual writer: a child forked now, or this process
    assert (result.directory / "interactive.html").stat().st_size > 100_000


def test_a_writer_that_died_leaves_the_page_to_the_usual_writer(tmp_path: Path, run: Run) -> None:
    job.start_early()
    early = job._early
    assert early is not None
    early.proc.kill()
    early.proc.join(timeout=10)
    result = write_report([run], tmp_path / "r")
    assert job._early is None
    assert _writer(result.directory) != early.proc.pid
    assert (result.directory / "interactive.html").stat().st_size > 100_000


def test_a_command_without_a_report_sends_it_away() -> None:
    job.start_early()
    early = job._early
    assert early is not None
    job.cancel_early()
    assert job._early is None
    assert not early.proc.is_alive()  # ended at once, not after bokeh's import
    job.cancel_early()  # twice: nothing to do


def test_no_early_writer_while_threads_run(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(job, "_can_fork", REAL_CAN_FORK)
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        job.start_early()
        assert job._early is None  # a fork now could copy a held lock
    finally:
        stop.set()
        thread.join()


def test_a_long_log_starts_no_early_writer(tmp_path: Path) -> None:
    big, small = tmp_path / "big.mcap", tmp_path / "small.mcap"
    with open(big, "wb") as f:
        f.truncate(job.EARLY_MAX_INPUT_BYTES + 1)  # sparse: no disk used
    small.write_bytes(b"x")
    job.start_early(big)
    assert job._early is None
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "a.db3").write_bytes(b"x")
    job.start_early(bag)
    assert job._early is not None
    job.cancel_early()
    job.start_early(small)
    assert job._early is not None


@pytest.mark.parametrize("early", [True, False], ids=["early writer", "forked after"])
def test_an_interrupted_writer_is_an_interrupt_not_a_failed_page(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch, early: bool
) -> None:
    """Ctrl-C reaches every process of the command: the page's writer's interrupt is the
    command's (exit 130, "interrupted"), not an error naming a page in a staging folder."""

    def interrupted(ctx: ReportContext, directory: Path, title: str) -> Path:
        raise KeyboardInterrupt

    monkeypatch.setattr(job, "_write", interrupted)  # before the fork: the child has it
    monkeypatch.setattr(job, "FORK_MIN_TICKS", 1)
    if early:
        job.start_early()
        assert job._early is not None
    with pytest.raises(KeyboardInterrupt):
        write_report([run], tmp_path / "r")
    assert not (tmp_path / "r").exists()  # nothing half written


def test_a_report_that_fails_ends_the_writer_and_raises_its_own_error(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    from flightlog.report import build

    def failing(*args: object, **kwargs: object) -> None:
        raise RuntimeError("a figure failed")

    monkeypatch.setattr(build, "render_figures", failing)
    job.start_early()
    early = job._early
    assert early is not None
    with pytest.raises(RuntimeError, match="a figure failed"):
        write_report([run], tmp_path / "r")
    assert not early.proc.is_alive()
