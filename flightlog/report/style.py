"""Shared look of the report figures: colours per signal, event markers, saving.

One colour per signal across every figure (the vehicle's body axes x/y/z are
red/green/blue as in robotics viewers, the quaternion scalar part grey; each
switching term has its own colour, reused for the event it triggers).  In a
comparison the runs differ by line style, never by colour, so a signal keeps
its colour.  Event times are drawn as thin vertical lines, lettered as in the
paper's Fig. 16 (a: tossing detected, b: free fall detected, c: recovery
achieved); letters that would collide are stacked or dropped, never overlapped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from controller import Trace

COMPONENT = {"w": "#5f5f5f", "x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}
"""Quaternion / vector components: scalar grey, x red, y green, z blue."""

SIGNAL = {
    "acc_norm": "#303030",
    "gamma_mu": "#9467bd",
    "gamma_a": "#ff7f0e",
    "gamma_R": "#17becf",
    "gamma_theta": "#8c564b",
    "gamma_Omega": "#e377c2",
    "desired": "#000000",
    "z": "#1f77b4",
    "z_d": "#000000",
    "z_dot": "#2ca02c",
    "F": "#303030",
}
"""Colour of each named signal, the same in every figure."""

MOTOR = ("#a6761d", "#1b9e77", "#e7298a", "#3f3f9f")
"""Motors 1-4."""

MOTOR_WIDTHS = (2.4, 1.9, 1.4, 0.9)
"""Line widths of motors 1-4: when rotors command the same thrust, every line stays visible."""

RUN_STYLES = ("-", "--")
"""Line style of run A and run B in a comparison (colours stay per signal)."""

DESIRED_STYLES = ("--", ":")
"""Line style of a desired (reference) signal for run A and run B."""

RUN_PRIMES = ("", "′")
"""Event letters carry a prime for run B (a, b, c / a′, b′, c′)."""

FIGSIZE_WIDE = (10.0, 3.6)
"""One time-series panel [in]."""

DPI = 110
"""PNG resolution: a 10 in wide figure is 1100 px, readable on a laptop."""

RC: dict[str, Any] = {
    "font.size": 10.5,
    "axes.titlesize": 11.5,
    "axes.labelsize": 10.5,
    "legend.fontsize": 9.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.2,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "svg.fonttype": "none",
    "svg.hashsalt": "flightlog",
    "figure.max_open_warning": 0,
}
"""matplotlib rcParams applied while the report is drawn."""


@dataclass(frozen=True, slots=True)
class EventMark:
    """One event line: time [s], letter, colour, meaning and the run it belongs to."""

    t: float
    letter: str
    colour: str
    meaning: str
    run: int


_MEANING = {
    "a": ("gamma_mu", "a: tossing detected (γ_μ ≥ 0.5)"),
    "b": ("gamma_a", "b: free fall detected (γ_a < 0.5)"),
    "c": ("gamma_R", "c: recovery achieved (γ_R ≥ 0.5)"),
}

MIN_MARKED_FALL = 0.1
"""Free falls shorter than this [s] (one low sample at a catch or an impact) are shaded but
get no 'b' line; when no free fall is that long, the longest one is marked."""


def event_marks(trace: Trace, run: int = 0) -> list[EventMark]:
    """The a/b/c event lines of ``trace``: launches, free-fall starts, recoveries."""
    ev = trace.events
    falls = [iv for iv in ev.free_falls if iv[1] - iv[0] >= MIN_MARKED_FALL]
    if not falls and ev.free_falls:
        falls = [max(ev.free_falls, key=lambda iv: iv[1] - iv[0])]
    times = {
        "a": list(ev.launches),
        "b": [a for a, _ in falls],
        "c": list(ev.recoveries),
    }
    marks = []
    for letter, ts in times.items():
        sig, meaning = _MEANING[letter]
        for t in ts:
            marks.append(EventMark(t, letter + RUN_PRIMES[run], SIGNAL[sig], meaning, run))
    return sorted(marks, key=lambda m: m.t)


def shade_free_falls(ax: Axes, trace: Trace, run: int = 0) -> None:
    """Shade every free-fall interval (gamma_a < 0.5) of ``trace``: one artist per axis."""
    falls = trace.events.free_falls
    if not falls:
        return
    verts = [[(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)] for a, b in falls]
    ax.add_collection(
        PolyCollection(
            verts,
            transform=ax.get_xaxis_transform(),
            facecolors=SIGNAL["gamma_a"],
            alpha=0.13 if run == 0 else 0.08,
            linewidths=0.0,
            zorder=0.5,
        ),
        autolim=False,
    )


BUSY_EVENTS = 24
"""With more event lines than this in a figure they are drawn fainter and thinner."""

LETTER_ROW = 11.0
"""Height of one row of event letters above an axis [pt]."""

LETTER_WIDTH = 13.0
"""Horizontal room one event letter needs [pt]; closer letters go to the next row."""


def draw_events(
    axes: Sequence[Axes], marks: Sequence[EventMark], letters_on: Axes | None = None
) -> None:
    """Vertical lines for ``marks`` on every axis; letters above ``letters_on``.

    Letters are placed greedily from left to right in up to three rows just
    above the axis; one that would touch a placed letter in every row is left
    out (its line stays).
    """
    groups: dict[tuple[str, int], list[float]] = {}
    for m in marks:
        groups.setdefault((m.colour, m.run), []).append(m.t)
    busy = len(marks) > BUSY_EVENTS  # many deployments: fainter lines keep the data readable
    alpha, lw = (0.4, 0.6) if busy else (0.85, 0.9)
    for ax in axes:
        for (colour, run), ts in groups.items():  # one artist per colour and run
            ax.vlines(
                ts,
                0.0,
                1.0,
                transform=ax.get_xaxis_transform(),
                colors=colour,
                lw=lw,
                linestyles=cast(Any, RUN_STYLES[run]),
                alpha=alpha,
                zorder=1.5,
            )
    if letters_on is None or not marks:
        return
    ax = letters_on
    x0, x1 = ax.get_xlim()
    span = (x1 - x0) or 1.0
    width_pt = ax.get_position().width * ax.get_figure().get_figwidth() * 72.0  # type: ignore[union-attr]
    min_gap = LETTER_WIDTH / max(width_pt, 1.0)  # in axes fraction
    last: list[float] = [-1.0, -1.0, -1.0]
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    rows = 0
    for m in marks:
        f = (m.t - x0) / span
        if not 0.0 <= f <= 1.0:
            continue
        row = next((r for r in range(3) if f - last[r] >= min_gap), None)
        if row is None:
            continue
        last[row] = f
        rows = max(rows, row + 1)
        ax.annotate(
            m.letter,
            xy=(m.t, 1.0),
            xycoords=trans,
            xytext=(0.0, 2.0 + LETTER_ROW * row),
            textcoords="offset points",
            ha="center",
            va="bottom",
            color=m.colour,
            fontsize=10,
            fontweight="bold",
            annotation_clip=False,
        )
    for loc in ("left", "center", "right"):  # titles above the letters
        if ax.get_title(loc=loc):
            pad = 4.0 + LETTER_ROW * rows
            ax.set_title(ax.get_title(loc=loc), loc=loc, pad=pad)  # type: ignore[arg-type]


def event_handles(marks: Sequence[EventMark], labels: Sequence[str]) -> list[Any]:
    """Legend entries explaining the event letters (and the free-fall shading).

    One entry per kind of event; in a comparison its letters name both runs
    (``a, a′``), whose lines differ by style as every other signal does.
    """
    handles: list[Any] = [
        Patch(color=SIGNAL["gamma_a"], alpha=0.2, lw=0, label="free fall interval")
    ]
    kinds: dict[str, list[EventMark]] = {}
    for m in marks:
        kinds.setdefault(m.letter[0], []).append(m)
    for kind in sorted(kinds):
        ms = kinds[kind]
        letters = ", ".join(sorted({m.letter for m in ms}))
        meaning = ms[0].meaning.split(": ", 1)[1]
        handles.append(Line2D([], [], color=ms[0].colour, lw=0.9, label=f"{letters}: {meaning}"))
    return handles


def run_handles(labels: Sequence[str]) -> list[Any]:
    """Legend entries naming the runs of a comparison by their line style."""
    if len(labels) < 2:
        return []
    return [
        Line2D([], [], color="#303030", ls=RUN_STYLES[k], label=f"{lab} ({name})")
        for k, (lab, name) in enumerate(zip(labels, ("solid", "dashed"), strict=False))
    ]


@dataclass(frozen=True)
class MultiHandle:
    """A legend entry drawn as several short lines side by side (e.g. one per component)."""

    lines: tuple[Line2D, ...]
    label: str


def legend_above(fig: Figure, handles: Sequence[Any], ncols: int | None = None) -> None:
    """A figure legend above the axes, outside the data.

    ``handles`` are artists with labels or :class:`MultiHandle` entries.
    """
    if not handles:
        return
    n = ncols if ncols is not None else min(len(handles), 4)
    arts: list[Any] = [h.lines if isinstance(h, MultiHandle) else h for h in handles]
    labels = [h.label if isinstance(h, MultiHandle) else h.get_label() for h in handles]
    fig.legend(
        cast(Any, arts),
        labels,
        loc="outside upper center",
        ncols=n,
        frameon=False,
        handler_map={tuple: HandlerTuple(ndivide=None, pad=0.0)},
    )


def set_time_axis(ax: Axes, t0: float, t1: float, label: bool = True) -> None:
    """Common x axis: time [s] over ``[t0, t1]``."""
    if t1 > t0:
        ax.set_xlim(t0, t1)
    if label:
        ax.set_xlabel("time [s]")


def time_span(traces: Sequence[Trace]) -> tuple[float, float]:
    """Smallest interval [s] holding every Trace's ticks."""
    t0 = min(float(tr.time[0]) for tr in traces)
    t1 = max(float(tr.time[-1]) for tr in traces)
    return t0, t1


def save_figure(fig: Figure, directory: Path, name: str, formats: Sequence[str]) -> list[Path]:
    """Save ``fig`` as ``name.<fmt>`` for every format, then release it.

    The layout (constrained) is computed once, before the first format, and
    then frozen: saving would otherwise draw the whole figure one extra time
    just to lay it out.  Report figures are plain
    :class:`~matplotlib.figure.Figure` objects, never registered with pyplot,
    so nothing global is left open; the artists are cleared after saving to
    free their memory at once.
    """
    out = []
    try:
        fig.set_dpi(DPI)
        engine = fig.get_layout_engine()
        if engine is not None:
            engine.execute(fig)
            fig.set_layout_engine("none")
        for fmt in formats:
            path = directory / f"{name}.{fmt}"
            extra: dict[str, Any] = {"pil_kwargs": {"compress_level": 3}} if fmt == "png" else {}
            fig.savefig(path, format=fmt, dpi=DPI, metadata=_metadata(fmt), **extra)
            out.append(path)
    finally:
        fig.clear()
    return out


def _metadata(fmt: str) -> dict[str, Any]:
    """Reproducible files: no creation date in SVG/PNG metadata."""
    if fmt == "svg":
        return {"Date": None, "Creator": "flightlog"}
    if fmt == "png":
        return {"Software": "flightlog"}
    return {}


def finite_or_none(x: np.ndarray[Any, Any]) -> bool:
    """True when ``x`` has at least one finite value."""
    return bool(np.isfinite(x).any())
