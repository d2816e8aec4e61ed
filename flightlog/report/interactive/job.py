"""``interactive.html`` written beside the figures, by a forked child for long runs.

Kept apart from :mod:`flightlog.report.interactive.render` so that the process drawing the figures
never imports bokeh: the child imports it on the other core (bench_replay.py,
10 min at 1 kHz: bokeh's import is about 0.6 s of the command's serial part).

A command that knows it will write a report can start the page's writer before it
reads the log (:func:`start_early`): that child imports bokeh on the idle core while
this process imports its own libraries and runs the replay, and later receives the
runs by pipe (pickled: about 1.3 MB for the README's 18 s sample).  Runs too long to
send cheaply (:data:`EARLY_MAX_TICKS`) send it away, and a child forked after the
replay shares them instead, as before.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import threading
import warnings
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING

from flightlog.errors import OutputError
from flightlog.report.forked import child_result, end_child, freeze_child_imports, frozen

if TYPE_CHECKING:  # this module loads no matplotlib: a command starts the early writer first
    from flightlog.report.context import ReportContext

FORK_MIN_TICKS = 2_000
"""Pages of runs this long are written by a forked child while the figures are drawn
(bokeh's import and the page's models take about a second even for a short log)."""

EARLY_MAX_TICKS = 100_000
"""Runs of at most this many ticks are sent to an early writer (:func:`start_early`):
some 36 MB pickled, tens of milliseconds; longer ones are shared by a fork instead."""

EARLY_MAX_INPUT_BYTES = 16_000_000
"""Commands start an early writer only for logs of at most this size: longer ones make
runs too long to send (the README's 18 s sample is 0.4 MB for 3 601 ticks), and a
writer sent away has imported bokeh for nothing."""

_early: _EarlyWriter | None = None
"""This process's writer started by :func:`start_early`, until a report takes it."""


def _write(ctx: ReportContext, directory: Path, title: str) -> Path:
    from flightlog.report.interactive.render import write_interactive  # bokeh: imported here

    return write_interactive(ctx, directory, title)


def _write_in_child(conn: Connection, ctx: ReportContext, directory: Path, title: str) -> None:
    try:
        import flightlog.report.interactive.render  # noqa: F401  (bokeh)

        freeze_child_imports()
        _write(ctx, directory, title)
        conn.send(None)
    except BaseException as err:
        conn.send(f"{type(err).__name__}: {err}")
    finally:
        conn.close()


def _can_fork() -> bool:
    return (
        "fork" in mp.get_all_start_methods()
        and threading.active_count() == 1
        and not mp.current_process().daemon  # a pool or Dask worker may not have children
    )


def _early_child(jobs: Connection, parents_end: Connection, result: Connection) -> None:
    """The early writer: import bokeh now; later write the page it is sent, or nothing."""
    parents_end.close()  # else this process would hold its own pipe open
    try:
        import flightlog.report.interactive.render  # noqa: F401  (bokeh)

        freeze_child_imports()
        try:
            job = jobs.recv()
        except EOFError:  # the command ended (or failed) without a report
            return
        _write(*job)
        result.send(None)
    except BaseException as err:
        result.send(f"{type(err).__name__}: {err}")
    finally:
        result.close()


class _EarlyWriter:
    """A forked child importing bokeh before the runs exist (:func:`start_early`)."""

    def __init__(self) -> None:
        mpc = mp.get_context("fork")
        jobs, self._jobs = mpc.Pipe(duplex=False)
        self.result, child_result_end = mpc.Pipe(duplex=False)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", ".*fork.*", DeprecationWarning)
            # daemon: ended with this process if it never sends a job (no join at exit)
            self.proc = mpc.Process(
                target=_early_child, args=(jobs, self._jobs, child_result_end), daemon=True,
                name="flightlog-interactive",
            )  # fmt: skip
            with frozen():
                self.proc.start()
        jobs.close()
        child_result_end.close()

    def take(self, ctx: ReportContext, directory: Path, title: str) -> bool:
        """Hand the child its page; False (the child sent away) where it could not be sent."""
        try:
            self._jobs.send((ctx, directory, title))  # pickled whole before a byte is sent
        except Exception:  # a run that does not pickle, a child that died: write it as without
            self.stop()
            return False
        self._jobs.close()
        return True

    def stop(self) -> None:
        """Send the child away without a page (at once: it holds nothing but imports)."""
        self._jobs.close()
        end_child(self.result, self.proc)


def start_early(log: Path | None = None) -> None:
    """Start the writer of this process's next ``interactive.html`` now (bokeh's import),
    where fork exists; a no-op elsewhere, when one is waiting already, or when the
    ``log`` it will show (a file or a bag's folder) is longer than
    :data:`EARLY_MAX_INPUT_BYTES`."""
    global _early
    if log is not None and _input_bytes(log) > EARLY_MAX_INPUT_BYTES:
        return
    if _early is None and _can_fork():
        with contextlib.suppress(OSError):  # no fork now (no memory, no processes left)
            _early = _EarlyWriter()


def _input_bytes(log: Path) -> int:
    """Size of a log file, or of the files directly in a log folder (a ROS 2 bag)."""
    try:
        if log.is_dir():
            return sum(p.stat().st_size for p in log.iterdir() if p.is_file())
        return log.stat().st_size
    except OSError:
        return 0


def cancel_early() -> None:
    """Send away the writer :func:`start_early` started, if no report took it."""
    global _early
    early, _early = _early, None
    if early is not None:
        early.stop()


class InteractiveJob:
    """``interactive.html`` being written: by a forked child for long runs, else at once.

    The child shares the runs without copying them, so on two cores the page
    and the figures are made side by side; :meth:`wait` raises an
    :class:`~flightlog.errors.OutputError` when it failed.
    """

    def __init__(self, ctx: ReportContext, directory: Path, title: str) -> None:
        global _early
        self.path = directory / "interactive.html"
        self._proc: mp.process.BaseProcess | None = None
        ticks = sum(len(r.trace) for r in ctx.runs)
        if _early is not None and ticks <= EARLY_MAX_TICKS:
            early, _early = _early, None
            if early.take(ctx, directory, title):
                self._proc, self._conn = early.proc, early.result
                return
        cancel_early()
        fork = _can_fork()
        if ticks < FORK_MIN_TICKS or not fork:
            _write(ctx, directory, title)
            return
        mpc = mp.get_context("fork")
        self._conn, child = mpc.Pipe(duplex=False)
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", ".*fork.*", DeprecationWarning)
            self._proc = mpc.Process(target=_write_in_child, args=(child, ctx, directory, title))
            with frozen():
                self._proc.start()
        child.close()

    def wait(self) -> None:
        """Wait for the child, if any; raise its error."""
        if self._proc is None:
            return
        message = child_result(self._conn, self._proc)
        self._proc = None
        if message is not None:
            raise OutputError(self.path, f"interactive page not written: {message}")

    def abandon(self) -> None:
        """End the child, if any, without its page (the report failed meanwhile: its
        error, not the child's, is the one to raise)."""
        if self._proc is not None:
            end_child(self._conn, self._proc)
            self._proc = None
