"""Progress bars for long work: rich on a TTY, silent otherwise."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Protocol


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
