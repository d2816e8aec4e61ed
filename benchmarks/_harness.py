"""The one harness every benchmark in ``benchmarks/`` uses.

What it gives each figure:

* **warm-up, then N repeats**: :func:`measure` calls the function ``warmup`` times
  untimed (imports, first-touch memory, numba loading its cache), then times
  ``repeat`` calls with :func:`time.perf_counter`;
* **one statistic**: the median of the repeats, printed with the min and max
  beside it (on a shared machine the spread is part of the result);
* **the same treatment for every contender**: :func:`compare` runs a list of
  named :class:`Contender` s with one warm-up and one repeat count, interleaving
  the repeats (A B C A B C ...) so that a change of load on the machine falls
  on all of them alike; :func:`print_comparison` prints them as one table with
  each row's ratio to a baseline row (``previous`` vs ``now`` for issue 16);
* **a temporary numba cache**: importing this module points ``NUMBA_CACHE_DIR``
  at a fresh temporary directory (child processes inherit it), so a benchmark
  neither reads a stale cache nor leaves one behind; it is removed at exit (a
  benchmark's own child process that imports this module shares its parent's).
  :func:`scratch_cache` gives another empty one, for cold-compile timings in
  fresh processes.  Import this module before anything that imports numba
  (controller, plant, sim, flightlog): numba reads the variable once, at import;
* **the machine's load**: :func:`session` prints the 1/5/15-minute load average
  and the core count before the work and again after it.

Timing is printed, never asserted (tests never time anything).
"""

from __future__ import annotations

import atexit
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

if "numba" in sys.modules:  # too late: numba has read NUMBA_CACHE_DIR already
    raise RuntimeError("import benchmarks/_harness.py before anything that imports numba")

_SHARED = "FLIGHTLOG_BENCH_NUMBA_CACHE"
if os.environ.get(_SHARED) and Path(os.environ[_SHARED]).is_dir():
    CACHE_DIR = Path(os.environ[_SHARED])  # a benchmark's own child: share; the parent removes it
else:
    CACHE_DIR = Path(tempfile.mkdtemp(prefix="flightlog-bench-numba-"))
    os.environ[_SHARED] = str(CACHE_DIR)
    atexit.register(shutil.rmtree, CACHE_DIR, ignore_errors=True)
"""This run's numba cache (``NUMBA_CACHE_DIR``), removed at exit."""
os.environ["NUMBA_CACHE_DIR"] = str(CACHE_DIR)


@dataclass(frozen=True)
class Timing:
    """The repeats of one measured thing.

    Attributes
    ----------
    name : what was measured.
    times : wall time of each repeat [s].
    count : units of work per call (samples, messages, steps), for rates; None: no rate.
    unit : what ``count`` counts (``"samples"``), printed as ``<unit>/s``.
    """

    name: str
    times: tuple[float, ...]
    count: float | None = None
    unit: str = ""

    @property
    def median(self) -> float:
        """Median wall time [s]: the statistic every benchmark reports."""
        return statistics.median(self.times)

    @property
    def min(self) -> float:
        """Fastest repeat [s]."""
        return min(self.times)

    @property
    def max(self) -> float:
        """Slowest repeat [s]."""
        return max(self.times)

    @property
    def rate(self) -> float:
        """``count`` per second at the median time (NaN without a count)."""
        return float("nan") if self.count is None else self.count / self.median

    def spread(self) -> str:
        """``median s (min-max, N repeats)``."""
        return (
            f"{self.median:.3f} s (min {self.min:.3f}, max {self.max:.3f}, {len(self.times)} runs)"
        )


@dataclass(frozen=True)
class Contender:
    """One named entry of a comparison: a call, and the work one call does."""

    name: str
    fn: Callable[[], object]
    count: float | None = None
    unit: str = ""
    setup: Callable[[], object] | None = None
    """Run, untimed, before every call (warm-ups included): clear an output, reset a state."""


def _timed(fn: Callable[[], object], setup: Callable[[], object] | None = None) -> float:
    if setup is not None:
        setup()
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def measure(
    fn: Callable[[], object],
    *,
    name: str = "",
    repeat: int = 5,
    warmup: int = 1,
    count: float | None = None,
    unit: str = "",
    setup: Callable[[], object] | None = None,
) -> Timing:
    """Call ``fn`` ``warmup`` times untimed, then ``repeat`` times timed (``setup`` before each)."""
    return compare([Contender(name, fn, count, unit, setup)], repeat=repeat, warmup=warmup)[0]


def compare(contenders: Sequence[Contender], *, repeat: int = 5, warmup: int = 1) -> list[Timing]:
    """Time every contender with the same warm-up and repeats, repeats interleaved."""
    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")
    if len({c.name for c in contenders}) != len(contenders):
        raise ValueError("contenders need distinct names")
    for _ in range(warmup):
        for c in contenders:
            _timed(c.fn, c.setup)
    times: dict[str, list[float]] = {c.name: [] for c in contenders}
    for _ in range(repeat):
        for c in contenders:
            times[c.name].append(_timed(c.fn, c.setup))
    return [Timing(c.name, tuple(times[c.name]), c.count, c.unit) for c in contenders]


def from_times(
    name: str, times: Sequence[float], count: float | None = None, unit: str = ""
) -> Timing:
    """A :class:`Timing` of repeats timed elsewhere (another interpreter, a subprocess)."""
    return Timing(name, tuple(float(t) for t in times), count, unit)


def _si(value: float) -> str:
    """``1234567`` -> ``1.23 M``."""
    for scale, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(value) >= scale:
            return f"{value / scale:.2f} {prefix}"
    return f"{value:.1f} "


def comparison_table(
    timings: Sequence[Timing], *, baseline: str | None = None, title: str = ""
) -> str:
    """A table of ``timings``: median, min, max [s], rate at the median, ratio to ``baseline``.

    The ratio is ``baseline median / row median`` (above 1: faster than the
    baseline) when both are times of the same work, and the ratio of rates when
    the rows do different amounts of work (both have a count).  ``baseline``
    defaults to the first row.
    """
    if not timings:
        return title
    base = next((t for t in timings if t.name == baseline), timings[0])
    width = max(12, *(len(t.name) for t in timings)) + 2
    rates = [f"{_si(t.rate)}{t.unit}/s" if t.count is not None else "" for t in timings]
    rw = max(20, *(len(r) + 2 for r in rates))  # a wide unit never runs into "runs"
    head = f"{'':<{width}}{'median s':>10}{'min s':>9}{'max s':>9}{'runs':>6}"
    head += f"{'rate (median)':>{rw}}"
    head += f"{'vs ' + base.name:>{max(8, len(base.name) + 5)}}"
    lines = [title] if title else []
    lines += [head, "-" * len(head)]
    for t, rate in zip(timings, rates, strict=True):
        if t.count is not None and base.count is not None:
            ratio = t.rate / base.rate
        else:
            ratio = base.median / t.median
        lines.append(
            f"{t.name:<{width}}{t.median:>10.3f}{t.min:>9.3f}{t.max:>9.3f}{len(t.times):>6}"
            f"{rate:>{rw}}{ratio:>{max(8, len(base.name) + 5)}.2f}x"
        )
    return "\n".join(lines)


def print_comparison(
    timings: Sequence[Timing], *, baseline: str | None = None, title: str = ""
) -> None:
    """Print :func:`comparison_table` (``previous`` vs ``now``: pass ``baseline="previous"``)."""
    print(comparison_table(timings, baseline=baseline, title=title), flush=True)


def load() -> tuple[float, float, float]:
    """The 1, 5 and 15-minute load averages (NaN where the platform has none)."""
    try:
        return os.getloadavg()
    except (AttributeError, OSError):
        return (float("nan"),) * 3


def _load_line(when: str) -> str:
    one, five, fifteen = load()
    return (
        f"load average {when}: {one:.2f} / {five:.2f} / {fifteen:.2f} (1/5/15 min) "
        f"on {os.cpu_count()} cores"
    )


@contextmanager
def session(title: str) -> Iterator[None]:
    """Print what and where before the work, and the machine's load before and after it."""
    print(f"== {title}", flush=True)
    print(
        f"python {platform.python_version()} on {platform.machine()}, "
        f"numba cache {CACHE_DIR} (temporary)"
    )
    print(_load_line("before"), flush=True)
    t0 = time.perf_counter()
    try:
        yield
    finally:
        print(f"\n{_load_line('after')}; benchmark took {time.perf_counter() - t0:.0f} s")
        if load()[0] > (os.cpu_count() or 1) * 0.75:
            print("the machine was busy with other work: treat these figures as noisy")


@contextmanager
def scratch_cache() -> Iterator[dict[str, str]]:
    """An environment whose ``NUMBA_CACHE_DIR`` is a new empty directory (for a fresh process)."""
    d = Path(tempfile.mkdtemp(prefix="cold-", dir=CACHE_DIR))
    try:
        yield dict(os.environ, NUMBA_CACHE_DIR=str(d))
    finally:
        shutil.rmtree(d, ignore_errors=True)
