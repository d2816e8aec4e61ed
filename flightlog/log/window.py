"""A time window of a log or a Trace: ``--start`` / ``--end``.

Each bound is either seconds from the log's start (its first sample, ``t = 0``:
``--start 21``) or an absolute time: an ISO 8601 date-time
(``2012-11-14T15:33:45.9Z``; without a zone it is UTC) or Unix seconds
(``1352907225.9``; any number from 1e9, i.e. September 2001, on, since no log
lasts that long).  An absolute bound needs the log's absolute start
(``metadata.start_ns``); without it the bound is refused, not guessed.

Cropping keeps every sample with ``start <= t <= end`` and the events inside,
and keeps the times as they were (seconds from the log's own first sample), so
the free fall at 21.4 s of a log is at 21.4 s in its window too; writers stamp
``start_ns + t``, so absolute times survive a ``convert`` either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from controller import Trace
from flightlog.errors import MissingStreamError, ParameterError
from flightlog.log.types import FlightLog

ABSOLUTE_FROM = 1e9
"""A plain number at least this large is Unix seconds, not seconds from the start."""


@dataclass(frozen=True)
class Bound:
    """One end of a window: seconds from the start, or an absolute time [ns]."""

    text: str
    relative_s: float | None = None
    absolute_ns: int | None = None

    @classmethod
    def parse(cls, text: str, name: str) -> Bound:
        """``--start``/``--end`` text -> a bound (raises InputError naming the option)."""
        s = text.strip()
        try:
            x = float(s)
        except ValueError:
            x = math.nan
        if math.isfinite(x):
            if abs(x) >= ABSOLUTE_FROM:
                return cls(s, absolute_ns=round(x * 1e9))
            return cls(s, relative_s=x)
        try:
            stamp = datetime.fromisoformat(s.replace("Z", "+00:00"))
        except ValueError:
            raise ParameterError(
                name, f"{text!r} is neither seconds nor an ISO 8601 date-time"
            ) from None
        if stamp.tzinfo is None:
            stamp = stamp.replace(tzinfo=UTC)
        delta = stamp - datetime(1970, 1, 1, tzinfo=UTC)
        ns = (delta.days * 86_400 + delta.seconds) * 1_000_000_000 + delta.microseconds * 1000
        return cls(s, absolute_ns=ns)

    def seconds(self, start_ns: int, source: str, name: str) -> float:
        """This bound in seconds from the log's first sample (start at ``start_ns``)."""
        if self.relative_s is not None:
            return self.relative_s
        assert self.absolute_ns is not None
        if not start_ns:
            raise MissingStreamError(
                source,
                "time",
                f"{name} {self.text} is an absolute time, but the log's absolute start is "
                "unknown: give it in seconds from the log's start",
            )
        return (self.absolute_ns - start_ns) * 1e-9


@dataclass(frozen=True)
class TimeWindow:
    """``--start`` and ``--end`` (either may be absent)."""

    start: Bound | None = None
    end: Bound | None = None

    @classmethod
    def parse(cls, start: str | None, end: str | None) -> TimeWindow | None:
        """From the option texts; None when neither is given."""
        if start is None and end is None:
            return None
        return cls(
            None if start is None else Bound.parse(start, "--start"),
            None if end is None else Bound.parse(end, "--end"),
        )

    def seconds(self, start_ns: int, source: str) -> tuple[float, float]:
        """``(lo, hi)`` in seconds from the first sample (open ends are infinite)."""
        lo = -math.inf if self.start is None else self.start.seconds(start_ns, source, "--start")
        hi = math.inf if self.end is None else self.end.seconds(start_ns, source, "--end")
        if not lo < hi:
            raise ParameterError("--end", f"the window {lo:g}..{hi:g} s is empty (end <= start)")
        return lo, hi

    def describe(self, lo: float, hi: float) -> str:
        """One conversion line."""
        ends = [
            "start" if math.isinf(lo) else f"{lo:.3f} s",
            "end" if math.isinf(hi) else f"{hi:.3f} s",
        ]
        return (
            f"window: samples from {ends[0]} to {ends[1]} kept (--start/--end; times stay "
            "seconds from the log's first sample)"
        )


def crop_log(log: FlightLog, window: TimeWindow) -> FlightLog:
    """``log`` with only the samples and events inside ``window`` (in place; returned)."""
    source = log.metadata.source
    lo, hi = window.seconds(log.metadata.start_ns, source)
    span = (0.0, log.duration)
    for role in list(log.streams):
        df = log.streams[role]
        t = df["t"].to_numpy(dtype=np.float64)
        keep = (t >= lo) & (t <= hi)
        if keep.all():
            continue
        if keep.any():
            log.streams[role] = df[keep].reset_index(drop=True)
        else:
            del log.streams[role]
    if not log.streams:
        raise MissingStreamError(
            source,
            "time",
            f"no sample between {lo:g} and {hi:g} s (the log spans {span[0]:g}-{span[1]:.3f} s)",
        )
    log.events = [e for e in log.events if lo <= e.t <= hi]
    log.metadata.conversions.append(window.describe(lo, hi))
    log.metadata.extra["window"] = {
        "start_s": None if math.isinf(lo) else lo,
        "end_s": None if math.isinf(hi) else hi,
        "start_ns": None if math.isinf(lo) else log.metadata.start_ns + round(lo * 1e9),
        "end_ns": None if math.isinf(hi) else log.metadata.start_ns + round(hi * 1e9),
    }
    return log


def crop_trace(trace: Trace, window: TimeWindow, source: Path) -> Trace:
    """A Trace with only the ticks inside ``window`` (events found again in them).

    Absolute bounds need the Trace's ``start_ns`` metadata (written by ``replay``).
    """
    start_ns = int(trace.metadata.get("start_ns") or 0)
    lo, hi = window.seconds(start_ns, str(source))
    t = trace.time
    keep = (t >= lo) & (t <= hi)
    if not keep.any():
        raise MissingStreamError(
            str(source), "time", f"no tick between {lo:g} and {hi:g} s ({t[0]:g}-{t[-1]:g} s)"
        )
    ends = {"start_s": None if math.isinf(lo) else lo, "end_s": None if math.isinf(hi) else hi}
    meta = {**trace.metadata, "window": ends}
    return Trace.from_array(np.ascontiguousarray(trace.data[keep]), meta)
