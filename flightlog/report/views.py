"""A run's views written together: the figure report and the rerun recording.

:func:`write_views` is what ``flightlog replay --report DIR --rerun FILE.rrd``
calls.  When both are asked for and the platform can fork, the recording is
written by a forked child process (which shares the Trace without copying it)
while this process draws the figures, so on two cores the two overlap instead
of adding up; this process starts no thread, so the figures may still be drawn
by forked workers too.  Where fork is missing, or rerun has already run in
this process, the recording is written on a thread instead.  Each
output stays atomic on its own; a failure of either is raised after both have
finished, always as an :class:`~flightlog.errors.OutputError` naming the path,
whichever way (child process, thread, in-process) the recording was written.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
import threading
from collections.abc import Sequence
from multiprocessing.connection import Connection
from pathlib import Path

from flightlog.errors import OutputError
from flightlog.report.build import FORMATS, write_report
from flightlog.report.context import Run
from flightlog.report.forked import child_result, freeze_child_imports, frozen
from flightlog.report.rerun_export import export_rerun


def _record_in_child(conn: Connection, run: Run, path: Path) -> None:
    """Child process: write the recording, send back None or the error's text."""
    try:
        import rerun  # noqa: F401

        freeze_child_imports()
        export_rerun(run.trace, path, run.trajectory)
        conn.send(None)
    except BaseException as err:
        conn.send(f"{type(err).__name__}: {err}")
    finally:
        conn.close()


def _can_fork() -> bool:
    """Fork for the recording only where fork exists and rerun's native runtime has not
    started in this process (its threads would be missing, their locks maybe held, in a child).
    """
    return "fork" in mp.get_all_start_methods() and "rerun_bindings" not in sys.modules


class _Recording:
    """The rerun recording being written beside the report (child process or thread)."""

    def __init__(self, run: Run, path: Path) -> None:
        self.path = path
        self.error: BaseException | str | None = None
        if _can_fork():
            ctx = mp.get_context("fork")
            self._conn, child = ctx.Pipe(duplex=False)
            self._proc: mp.process.BaseProcess | None = ctx.Process(
                target=_record_in_child, args=(child, run, path), name="flightlog-rerun"
            )
            with frozen():
                self._proc.start()
            child.close()
            self._thread: threading.Thread | None = None
        else:
            self._proc = None
            self._thread = threading.Thread(target=self._record, args=(run,), daemon=True)
            self._thread.start()

    def _record(self, run: Run) -> None:
        try:
            export_rerun(run.trace, self.path, run.trajectory)
        except BaseException as err:  # re-raised in the caller's thread
            self.error = err

    def wait(self) -> None:
        """Wait for the recording; raise its error, if any."""
        if self._thread is not None:
            self._thread.join()
        if self._proc is not None:
            message = child_result(self._conn, self._proc)
            if message is not None:
                self.error = message
        if isinstance(self.error, BaseException):
            err = _as_output_error(self.error, self.path)
            if err is self.error:
                raise err
            raise err from self.error
        if self.error is not None:
            raise OutputError(self.path, f"rerun recording not written: {self.error}")


def _as_output_error(err: BaseException, path: Path) -> BaseException:
    """``err`` as the one error type :func:`write_views` raises (interrupts pass through)."""
    if isinstance(err, OutputError | KeyboardInterrupt | SystemExit):
        return err
    return OutputError(path, f"rerun recording not written: {type(err).__name__}: {err}")


def _record_here(run: Run, path: Path) -> Path:
    """Write the recording in this process, errors as :class:`OutputError`."""
    try:
        return export_rerun(run.trace, path, run.trajectory)
    except OutputError:
        raise
    except Exception as err:
        raise _as_output_error(err, path) from err


def write_views(
    run: Run,
    report: Path | None = None,
    rerun: Path | None = None,
    force: bool = False,
    formats: Sequence[str] = FORMATS,
) -> dict[str, Path]:
    """Write the report directory and/or the ``.rrd`` of ``run``.

    ``formats``: the files of each figure (PNG by default; ``("png", "svg")`` for
    ``--svg``).  Returns ``{"report": <index.html>, "rerun": <.rrd>}`` for what was asked.
    """
    written: dict[str, Path] = {}
    if report is None:
        if rerun is not None:
            written["rerun"] = _record_here(run, rerun)
        return written
    run.trace.store.resolve()  # once, before the recording's process forks
    with frozen():
        recording = _Recording(run, rerun) if rerun is not None else None
        try:
            written["report"] = write_report([run], report, force=force, formats=formats).index
        finally:
            if recording is not None:
                recording.wait()
    if rerun is not None:
        written["rerun"] = rerun
    return written
