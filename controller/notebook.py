"""Short text and HTML views of a Trace for a terminal or a notebook (``repr``, ``summary()``,
``_repr_html_``): events, outcome and a small inline figure of the three switches.

The figure is an inline SVG drawn here (a polyline per switch, at most
:data:`SPARK_POINTS` points), so a notebook needs neither matplotlib nor a file.
"""

from __future__ import annotations

import html
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from controller.trace import Trace

SPARK_POINTS = 400
SWITCH_COLOURS = {"gamma_mu": "#1f77b4", "gamma_a": "#ff7f0e", "gamma_R": "#2ca02c"}


def short_repr(trace: Trace) -> str:
    """One line: ticks, span, variant, launch and recovery."""
    t = trace.time
    span = f"{t[0]:.3f}-{t[-1]:.3f} s" if len(t) else "empty"
    ev = trace.events
    launch = "none" if ev.t_launch is None else f"{ev.t_launch:.3f} s"
    rec = "none" if ev.t_recovered is None else f"{ev.t_recovered:.3f} s"
    variant = trace.metadata.get("variant", "?")
    return (
        f"<Trace {len(trace)} ticks, {span}, variant {variant}, launch {launch}, recovered {rec}>"
    )


def summary(trace: Trace) -> str:
    """Human lines: what was replayed, then the events (:meth:`Events.summary`)."""
    meta = trace.metadata
    head = short_repr(trace)[1:-1]
    lines = [head]
    if meta.get("source"):
        lines.append(f"source: {meta['source']} ({meta.get('format', '?')})")
    lines.append(trace.events.summary())
    return "\n".join(lines)


def sparkline_svg(t: np.ndarray, series: dict[str, np.ndarray], width: int = 480) -> str:
    """An inline SVG of ``series`` (each in [0, 1]) against ``t`` [s]."""
    height, pad = 90, 4
    n = len(t)
    if n < 2:
        return ""
    idx = np.unique(np.linspace(0, n - 1, min(n, SPARK_POINTS)).astype(int))
    t0, t1 = float(t[0]), float(t[-1])
    scale = (width - 2 * pad) / (t1 - t0 if t1 > t0 else 1.0)
    xs = pad + (t[idx] - t0) * scale
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height + 16}" '
        f'role="img" aria-label="switches">'
    ]
    for k, (name, y) in enumerate(series.items()):
        ys = pad + (1.0 - np.clip(np.nan_to_num(y[idx]), 0, 1)) * (height - 2 * pad)
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(xs, ys, strict=True))
        colour = SWITCH_COLOURS.get(name, "#444")
        parts.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" points="{pts}"/>')
        parts.append(
            f'<text x="{pad + 70 * k}" y="{height + 12}" font-size="11" fill="{colour}">'
            f"{html.escape(name)}</text>"
        )
    parts.append(
        f'<text x="{width - pad}" y="{height + 12}" font-size="11" text-anchor="end">'
        f"{t0:.1f}-{t1:.1f} s</text></svg>"
    )
    return "".join(parts)


def to_html(trace: Trace) -> str:
    """The notebook view: a heading line, the events and outcome, the switches' figure."""
    ev = trace.events
    rows = [
        ("launch (gamma_mu >= 0.5)", ", ".join(f"{x:.3f} s" for x in ev.launches) or "none"),
        (
            "free fall (gamma_a < 0.5)",
            ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in ev.free_falls) or "none",
        ),
        ("recovered (gamma_R >= 0.5)", ", ".join(f"{x:.3f} s" for x in ev.recoveries) or "none"),
        ("reset", ", ".join(f"{x:.3f} s" for x in ev.resets) or "none"),
    ]
    out = ev.outcome()
    if out["ground_source"] is not None:
        what = "crashed" if out["crashed"] else "landed" if out["landed"] else "airborne"
        rows.append(("outcome", f"{what} ({out['ground_source']})"))
    rows += [("anomaly", f"{a.t:.3f} s {a.kind}: {a.text}") for a in ev.anomalies]
    table = "".join(
        f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
        for k, v in rows
    )
    fig = sparkline_svg(trace.time, {n: trace[n] for n in SWITCH_COLOURS})
    return (
        f"<div><p><b>{html.escape(short_repr(trace)[1:-1])}</b></p>"
        f"<table>{table}</table>{fig}</div>"
    )
