"""``interactive.html`` written beside the figures, by a forked child for long runs.

Kept apart from :mod:`flightlog.report.interactive.render` so that the process drawing the figures
never imports bokeh: the child imports it on the other core (bench_replay.py,
10 min at 1 kHz: bokeh's import is about 0.6 s of the command's serial part).
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import warnings
from multiprocessing.connection import Connection
from pathlib import Path

from flightlog.errors import OutputError
from flightlog.report.context import ReportContext
from flightlog.report.forked import child_result, freeze_child_imports, frozen

FORK_MIN_TICKS = 2_000
"""Pages of runs this long are written by a forked child while the figures are drawn
(bokeh's import and the page's models take about a second even for a short log)."""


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


class InteractiveJob:
    """``interactive.html`` being written: by a forked child for long runs, else at once.

    The child shares the runs without copying them, so on two cores the page
    and the figures are made side by side; :meth:`wait` raises an
    :class:`~flightlog.errors.OutputError` when it failed.
    """

    def __init__(self, ctx: ReportContext, directory: Path, title: str) -> None:
        self.path = directory / "interactive.html"
        self._proc: mp.process.BaseProcess | None = None
        ticks = sum(len(r.trace) for r in ctx.runs)
        fork = (
            "fork" in mp.get_all_start_methods()
            and threading.active_count() == 1
            and not mp.current_process().daemon  # a pool or Dask worker may not have children
        )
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
