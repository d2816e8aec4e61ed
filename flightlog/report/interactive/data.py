"""The data of the interactive page: every drawn signal of a run, at several resolutions.

A 10-minute log at 1 kHz has 600 000 ticks of some 55 drawn signals: about
130 MB as float32, far too much for a page that must open in a few seconds.
So the page carries each run's signals as

* **levels**: min/max envelopes (:func:`flightlog.report.decimate.envelope`)
  of the whole run, from an overview of :data:`OVERVIEW_BINS` groups down, a
  factor :data:`LEVEL_FACTOR` finer each, while they fit :data:`LEVEL_BUDGET`.
  Every extreme (a spike, the dip of a free fall) is in every level, so the
  overview already shows it;
* **windows**: the samples themselves, unreduced, around the events (each
  launch, free fall and recovery, widened by :data:`WINDOW_BEFORE` and
  :data:`WINDOW_AFTER`), in time order while they fit :data:`WINDOW_BUDGET`.

A log small enough (:data:`FULL_BUDGET`) is carried whole at full resolution,
as one level.  The page's script (:mod:`flightlog.report.interactive.js`) shows, for the
visible time range, the coarsest level with at least one min/max pair per
pixel column, and the samples where a window covers what is shown and no
level is fine enough.

Values are float32 (7 significant digits, plenty for a screen), times float64.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.report.decimate import envelope, window

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]

FULL_BUDGET = 8_000_000
"""A run whose signals fit in this many bytes is carried whole, at full resolution."""

OVERVIEW_BINS = 2048
"""Min/max groups of the coarsest level: about two per pixel column of a wide plot."""

LEVEL_FACTOR = 4
"""Each level has this many times more groups than the one before."""

LEVEL_BUDGET = 6_000_000
"""Bytes all levels of one run may take."""

WINDOW_BUDGET = 12_000_000
"""Bytes the full-resolution windows of one run may take."""

WINDOW_BEFORE = 1.0
"""Full resolution starts this long [s] before an event (a fall: before its start)."""

WINDOW_AFTER = 1.5
"""... and ends this long [s] after it (a fall: after its end)."""


@dataclass(frozen=True)
class Block:
    """Rows of a run's signals over a time span, decimated or not.

    Attributes
    ----------
    t : ``(M,)`` float64 times [s], sorted.
    values : ``(M, K)`` float32 signal values, one column per drawn signal.
    group : duration [s] of one min/max group (two rows); 0 for the samples themselves.
    """

    t: FloatArray
    values: F32Array
    group: float

    @property
    def nbytes(self) -> int:
        """Bytes the block takes in the page (before base64)."""
        return int(self.t.nbytes + self.values.nbytes)

    @property
    def span(self) -> tuple[float, float]:
        """First and last time [s]."""
        return float(self.t[0]), float(self.t[-1])


@dataclass(frozen=True)
class RunData:
    """One run's signals for the page: levels (coarsest first) and full-resolution windows.

    ``wanted`` counts the event windows asked for; ``windows`` holds those that
    fit the budget (the earliest first), ``full`` is True when the whole run is
    carried at full resolution.
    """

    columns: tuple[str, ...]
    levels: tuple[Block, ...]
    windows: tuple[Block, ...]
    wanted: int
    dt: float

    @property
    def full(self) -> bool:
        """True when the whole run is carried sample by sample."""
        return len(self.levels) == 1 and self.levels[0].group == 0.0

    @property
    def nbytes(self) -> int:
        """Bytes of every block."""
        return sum(b.nbytes for b in (*self.levels, *self.windows))


def merge_windows(spans: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted, non-overlapping union of ``spans`` [s]."""
    out: list[tuple[float, float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], b))
        else:
            out.append((a, b))
    return out


def event_spans(
    launches: Sequence[float],
    falls: Sequence[tuple[float, float]],
    recoveries: Sequence[float],
) -> list[tuple[float, float]]:
    """The windows [s] to keep at full resolution: around each event, merged."""
    spans = [(t - WINDOW_BEFORE, t + WINDOW_AFTER) for t in (*launches, *recoveries)]
    spans += [(a - WINDOW_BEFORE, b + WINDOW_AFTER) for a, b in falls]
    return merge_windows(spans)


def _block(t: FloatArray, values: npt.NDArray[np.floating[Any]], group: float) -> Block:
    return Block(np.ascontiguousarray(t), np.ascontiguousarray(values, dtype=np.float32), group)


def build_run_data(
    t: FloatArray,
    values: npt.NDArray[np.floating[Any]],
    columns: Sequence[str],
    spans: Sequence[tuple[float, float]] = (),
    *,
    full_budget: int = FULL_BUDGET,
    level_budget: int = LEVEL_BUDGET,
    window_budget: int = WINDOW_BUDGET,
) -> RunData:
    """Levels and windows of one run (see the module docstring).

    ``t`` ``(N,)`` sorted times [s]; ``values`` ``(N, K)`` signals in display
    units; ``spans`` the event windows [s] to keep at full resolution.
    """
    n = len(t)
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    row = 8 + 4 * values.shape[1]
    if n * row <= full_budget or n <= 2 * OVERVIEW_BINS:
        return RunData(tuple(columns), (_block(t, values, 0.0),), (), len(spans), dt)
    span = float(t[-1] - t[0])
    levels: list[Block] = []
    bins = OVERVIEW_BINS
    used = 0
    while 2 * bins < n:
        size = -(-n // bins)
        if size < 2:
            break
        if levels and used + 2 * bins * row > level_budget:
            break
        td, vd = envelope(t, values, bins)  # type: ignore[arg-type]  # float32 works as well
        levels.append(_block(td, vd, span * size / n))
        used += levels[-1].nbytes
        bins *= LEVEL_FACTOR
    windows: list[Block] = []
    used = 0
    for a, b in spans:
        sl = window(t, a, b)
        cost = (sl.stop - sl.start) * row
        if used + cost > window_budget:
            break
        windows.append(_block(t[sl], values[sl], 0.0))
        used += cost
    return RunData(tuple(columns), tuple(levels), tuple(windows), len(spans), dt)
