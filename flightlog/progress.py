"""Progress on stderr: bars for long work (rich on a TTY, silent otherwise), the compile notice."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol, TextIO

from controller.jit import CacheStatus


class Progress(Protocol):
    """What long-running code calls: ``advance(n)`` units done."""

    def advance(self, n: float = 1) -> None:
        """Record ``n`` more units of work done."""
        ...


class _Silent:
    def advance(self, n: float = 1) -> None:
        pass


class _Rich:
    def __init__(self, bar: object, task: object) -> None:
        self._bar = bar
        self._task = task

    def advance(self, n: float = 1) -> None:
        self._bar.advance(self._task, n)  # type: ignore[attr-defined]


def rate_text(speed: float | None, unit: str) -> str:
    """``"412 throws/s"`` (``"48.2 MB/s"`` for the unit ``B``)."""
    if speed is None:
        return ""
    if unit == "B":
        return f"{speed / 1e6:,.1f} MB/s"
    return f"{speed:,.0f} {unit}/s"


@contextmanager
def progress(
    description: str, total: float | None, enabled: bool = True, unit: str | None = None
) -> Iterator[Progress]:
    """A progress bar on stderr when ``enabled`` and stderr is a terminal; otherwise silent.

    Shows units done of the total, the rate and the estimated time left.  ``unit``
    names what is counted (default: the description's last word; ``"B"``: bytes).
    """
    if not enabled or not sys.stderr.isatty():
        yield _Silent()
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        ProgressColumn,
        Task,
        TaskProgressColumn,
        TextColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as RichProgress
    from rich.text import Text

    counted = unit or (description.split()[-1] if description.strip() else "units")

    class RateColumn(ProgressColumn):  # type: ignore[misc]
        """Units per second, e.g. ``412 throws/s``."""

        def render(self, task: Task) -> Text:
            text = rate_text(task.finished_speed or task.speed, counted)
            return Text(text, style="progress.data.speed")

    with RichProgress(
        TextColumn("{task.description}"),
        BarColumn(),
        TaskProgressColumn(),
        MofNCompleteColumn(),
        RateColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield _Rich(bar, task)


COMPILE_TEXT = "compiling the controller and plant kernels, first run only"
"""The line shown while the kernels compile (once per machine, see :mod:`controller.jit`)."""


class CompileNotice:
    """Says on stderr that the kernels are compiling: one line, a spinner on a terminal.

    Installed by the command line with :func:`controller.jit.set_compile_listener`.
    Only the first compilation of a process is announced; when compiled code
    cannot be cached, a warning line says where and why first.
    """

    FRAMES = "|/-\\"

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.shown = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def started(self, cache: CacheStatus) -> None:
        """Print the line (and start the spinner) the first time."""
        if self.shown:
            return
        self.shown = True
        if not cache.enabled:
            print(f"warning: {cache.describe()}", file=self.stream, flush=True)
        if not self.stream.isatty():
            print(COMPILE_TEXT, file=self.stream, flush=True)
            return
        self._thread = threading.Thread(target=self._spin, name="flightlog-compile", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self._stop.wait(0.1 if k else 0.0):
            frame = self.FRAMES[k % len(self.FRAMES)]
            self.stream.write(f"\r{COMPILE_TEXT} {frame} {time.monotonic() - t0:.0f} s")
            self.stream.flush()
            k += 1

    def finished(self, seconds: float) -> None:
        """Stop the spinner and leave the line with the time it took."""
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join()
        self._thread = None
        self.stream.write(f"\r{COMPILE_TEXT}: done in {seconds:.1f} s\x1b[K\n")
        self.stream.flush()
