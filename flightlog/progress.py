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


@contextmanager
def progress(description: str, total: float | None, enabled: bool = True) -> Iterator[Progress]:
    """A progress bar on stderr when ``enabled`` and stderr is a terminal; otherwise silent.

    Shows units done, rate and estimated time left.
    """
    if not enabled or not sys.stderr.isatty():
        yield _Silent()
        return
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        TaskProgressColumn,
        TextColumn,
        TimeRemainingColumn,
    )
    from rich.progress import Progress as RichProgress

    with RichProgress(
        TextColumn("{task.description}"),
        BarColumn(),
        TaskProgressColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield _Rich(bar, task)
