"""Drawing a whole report into a directory, atomically.

:data:`FIGURES` lists the figure set in the paper's order; each entry draws
from a :class:`~flightlog.report.context.ReportContext` and may decline with a
reason (no altitude, no position), which the page shows as a note.
:func:`write_report` renders every figure as PNG (and SVG when asked), writes
``index.html``, ``interactive.html`` (:mod:`flightlog.report.interactive.render`) and
``metrics.json`` into a temporary directory beside the
target and renames it into place only when everything succeeded
(:func:`flightlog.fileio.atomic_dir`): an interrupted or failed run leaves no
half-written report, and an existing non-empty directory is refused unless
``force``.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import os
import threading
import time
import warnings
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import matplotlib

from flightlog.fileio import atomic_dir
from flightlog.report.context import ReportContext, Run
from flightlog.report.figures import catalog as figures
from flightlog.report.forked import frozen, runnable_elsewhere
from flightlog.report.html import FigureEntry, render_html
from flightlog.report.interactive.job import InteractiveJob
from flightlog.report.metrics import metrics_dict, run_metrics
from flightlog.report.style import RC, save_figure

FORMATS = ("png",)
"""Files written per figure by default (the page shows the PNG)."""

WITH_SVG = ("png", "svg")
"""Files written per figure with ``--svg``: the same drawn figure saved twice."""


@dataclass
class ReportResult:
    """What :func:`write_report` wrote and how long each figure took [s]."""

    directory: Path
    figures: list[FigureEntry] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def index(self) -> Path:
        """The report page."""
        return self.directory / "index.html"


PARALLEL_MIN_TICKS = 2_000
"""Reports of at least this many ticks draw their figures in parallel processes.

A forked worker costs milliseconds and a figure a few tenths of a second whatever the
log's length (matplotlib's layout and text, not the decimated lines), so even the
README's 18 s sample (3 601 ticks) draws on both cores when one is free."""

_JOB: tuple[ReportContext, Path, tuple[str, ...]] | None = None
"""What forked workers draw: set in the parent just before the pool forks."""


def _render(
    spec: figures.FigureSpec, ctx: ReportContext, directory: Path, formats: Sequence[str]
) -> tuple[FigureEntry, float]:
    """Draw and save one figure; its page entry and the time it took [s]."""
    t0 = time.perf_counter()
    with matplotlib.rc_context(cast(Any, RC)):
        paths = save_figure(spec.draw(ctx), directory, spec.name, formats)
    png = next((p.read_bytes() for p in paths if p.suffix == ".png"), None)
    caption = spec.caption_for(ctx)
    entry = FigureEntry(spec.name, spec.title, caption, png, tuple(p.name for p in paths))
    return entry, time.perf_counter() - t0


def _render_in_worker(index: int) -> tuple[FigureEntry, float]:
    assert _JOB is not None
    return _render(figures.FIGURES[index], *_JOB)


def _workers(ctx: ReportContext, n_figures: int) -> int:
    """Processes to draw with: 2+ for long logs when a core is idle, else 1.

    Forked workers share the Trace without copying it.  Fork is used only
    while this process runs no other Python thread, and only onto cores no one
    else wants now (:func:`~flightlog.report.forked.runnable_elsewhere`: on a busy
    machine extra processes only compete for the same cores and the memory bus).
    """
    ticks = sum(len(r.trace) for r in ctx.runs)
    cpus = os.cpu_count() or 1
    if ticks < PARALLEL_MIN_TICKS or cpus < 2 or "fork" not in mp.get_all_start_methods():
        return 1
    if threading.active_count() > 1:
        return 1
    free = cpus - runnable_elsewhere()
    return max(1, min(int(free + 0.5), cpus, n_figures, 4))


def prepare(ctx: ReportContext) -> None:
    """Compute what several figures (and the processes drawing them) read, once, here.

    The Traces' derived columns, each run's decimated table, data gaps, the
    attitude quaternions and their Euler angles: forked workers inherit them instead of
    each computing them (and loading the compiled conversion: numba's start-up, some
    0.4 s of CPU, in the page's writer started before the replay).
    """
    for k, run in enumerate(ctx.runs):
        run.trace.store.resolve()
        ctx.decimated(k)
        ctx.gaps(k)
        for prefix in ("q", "q_d"):
            ctx.euler(k, prefix)  # and the quaternion it is made of


def render_figures(
    ctx: ReportContext,
    directory: Path,
    formats: Sequence[str] = FORMATS,
    workers: int | None = None,
) -> tuple[list[FigureEntry], dict[str, float]]:
    """Draw every applicable figure into ``directory``; skipped ones carry their reason.

    ``workers`` processes draw in parallel (default: :func:`_workers`); the
    page entries keep the order of :data:`~flightlog.report.figures.FIGURES`.
    """
    global _JOB
    specs = figures.FIGURES
    reasons = [spec.skip(ctx) for spec in specs]
    todo = [i for i, r in enumerate(reasons) if r is None]
    n = _workers(ctx, len(todo)) if workers is None else max(1, workers)
    done: dict[int, tuple[FigureEntry, float]] = {}
    if n > 1:
        _JOB = (ctx, directory, tuple(formats))
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", ".*fork.*", DeprecationWarning)
                with ProcessPoolExecutor(n, mp_context=mp.get_context("fork")) as pool:
                    with frozen():  # forks every worker at the first submit
                        drawn = pool.map(_render_in_worker, todo)
                    done = dict(zip(todo, drawn, strict=True))
        finally:
            _JOB = None
    else:
        done = {i: _render(specs[i], ctx, directory, formats) for i in todo}
    entries: list[FigureEntry] = []
    for i, (spec, reason) in enumerate(zip(specs, reasons, strict=True)):
        if reason is not None:
            entries.append(
                FigureEntry(spec.name, spec.title, spec.caption_for(ctx), None, (), reason)
            )
        else:
            entries.append(done[i][0])
    return entries, {specs[i].name: done[i][1] for i in todo}


def default_title(runs: Sequence[Run]) -> str:
    """'flightlog report: <input>' or 'flightlog comparison: A vs B'."""
    if len(runs) == 1:
        src = runs[0].trace.metadata.get("source") or runs[0].label
        return f"flightlog report: {Path(str(src)).name}"
    return "flightlog comparison: " + " vs ".join(r.label for r in runs)


def _write_into(
    tmp: Path, ctx: ReportContext, title: str, formats: Sequence[str], workers: int | None
) -> tuple[list[FigureEntry], dict[str, float]]:
    """The report's files into the staging folder ``tmp``: the figures, and meanwhile
    ``interactive.html``; then ``index.html`` and ``metrics.json``."""
    interactive = InteractiveJob(ctx, tmp, title)  # interactive.html
    try:
        entries, timings = render_figures(ctx, tmp, formats, workers)
    except BaseException:
        interactive.abandon()
        raise
    interactive.wait()
    metrics = [run_metrics(r.trace) for r in ctx.runs]
    (tmp / "index.html").write_text(render_html(ctx, entries, metrics, title), encoding="utf-8")
    payload = {
        "runs": [
            {"label": r.label, "events": r.trace.events.to_dict(), "metrics": metrics_dict(m)}
            for r, m in zip(ctx.runs, metrics, strict=True)
        ],
        "figures": {e.name: (list(e.files) if e.skipped is None else e.skipped) for e in entries},
    }
    (tmp / "metrics.json").write_text(json.dumps(payload, indent=1), encoding="utf-8")
    return entries, timings


def write_report(
    runs: Sequence[Run],
    out: str | Path,
    *,
    force: bool = False,
    title: str | None = None,
    formats: Sequence[str] = FORMATS,
    workers: int | None = None,
) -> ReportResult:
    """Write the report of one run (or the comparison of two) into the directory ``out``.

    ``workers``: processes drawing the figures (default: several for long
    logs, see :data:`PARALLEL_MIN_TICKS`; 1 draws in this process).

    Raises :class:`~flightlog.errors.OutputError` when ``out`` exists and is
    not empty and ``force`` is false; nothing is written then.
    """
    ctx = ReportContext(tuple(runs))
    target = Path(out)
    with frozen():  # the collector skips the caller's objects, here and in the forks
        prepare(ctx)
        with atomic_dir(target, force) as tmp:
            entries, timings = _write_into(tmp, ctx, title or default_title(runs), formats, workers)
    return ReportResult(target, entries, timings)
