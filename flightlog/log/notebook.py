"""Short text and HTML views of a FlightLog for a terminal or a notebook (``repr``,
``summary()``, ``_repr_html_``): its streams with rates and spans, and its events.
The Trace's own views are :mod:`controller.notebook`."""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from flightlog.log.types import FlightLog

EVENTS_SHOWN = 12


def stream_rows(log: FlightLog) -> list[tuple[str, int, float, float, float, str]]:
    """``(role, samples, rate [Hz], first [s], last [s], columns)`` of every stream."""
    rows = []
    for role, df in log.streams.items():
        t = df["t"].to_numpy(np.float64)
        n = len(t)
        rate = (n - 1) / (t[-1] - t[0]) if n > 1 and t[-1] > t[0] else float("nan")
        first, last = (float(t[0]), float(t[-1])) if n else (float("nan"), float("nan"))
        cols = ", ".join(c for c in df.columns if c != "t")
        rows.append((role, n, rate, first, last, cols))
    return rows


def short_repr(log: FlightLog) -> str:
    """One line: source, format, streams and span."""
    m = log.metadata
    roles = ", ".join(f"{r} {n} @ {rate:.0f} Hz" for r, n, rate, *_ in stream_rows(log))
    return (
        f"<FlightLog {m.source or '(in memory)'} ({m.format or '?'}): {roles or 'no streams'}; "
        f"{log.duration:.2f} s, {len(log.events)} event(s), {len(m.warnings)} warning(s)>"
    )


def summary(log: FlightLog) -> str:
    """Human lines: source, streams (samples, rate, span, columns), events, warnings."""
    m = log.metadata
    lines = [f"{m.source or '(in memory)'} ({m.format or '?'}), {log.duration:.3f} s"]
    for role, n, rate, first, last, cols in stream_rows(log):
        lines.append(
            f"  {role:<10} {n:>8} samples {rate:8.1f} Hz  {first:.3f}-{last:.3f} s  {cols}"
        )
    for e in log.events[:EVENTS_SHOWN]:
        lines.append(f"  event {e.t:9.3f} s  {e.kind}: {e.text}")
    if len(log.events) > EVENTS_SHOWN:
        lines.append(f"  ... and {len(log.events) - EVENTS_SHOWN} more event(s)")
    lines += [f"  warning: {w}" for w in m.warnings]
    return "\n".join(lines)


def to_html(log: FlightLog) -> str:
    """The notebook view: a table of streams and one of events."""
    m = log.metadata
    e = html.escape
    head = (
        "<tr><th>stream</th><th>samples</th><th>rate [Hz]</th><th>span [s]</th>"
        "<th>columns</th></tr>"
    )
    body = "".join(
        f"<tr><td>{e(r)}</td><td>{n}</td><td>{rate:.1f}</td><td>{a:.3f}-{b:.3f}</td>"
        f"<td>{e(c)}</td></tr>"
        for r, n, rate, a, b, c in stream_rows(log)
    )
    events = "".join(
        f"<tr><td>{ev.t:.3f}</td><td>{e(ev.kind)}</td><td>{e(ev.text)}</td></tr>"
        for ev in log.events[:EVENTS_SHOWN]
    )
    more = len(log.events) - EVENTS_SHOWN
    ev_table = (
        f"<table><tr><th>t [s]</th><th>event</th><th>text</th></tr>{events}</table>"
        + (f"<p>... and {more} more event(s)</p>" if more > 0 else "")
        if log.events
        else "<p>no events</p>"
    )
    warns = "".join(f"<li>{e(w)}</li>" for w in m.warnings)
    return (
        f"<div><p><b>{e(m.source or '(in memory)')}</b> ({e(m.format or '?')}), "
        f"{log.duration:.3f} s, start {m.start_ns} ns, time source {e(m.time_source)}</p>"
        f"<table>{head}{body}</table>{ev_table}" + (f"<ul>{warns}</ul>" if warns else "") + "</div>"
    )
