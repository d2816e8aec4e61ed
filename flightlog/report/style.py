"""Shared look of the report figures: colours per signal, event lines, gaps, saving.

One colour per signal across every figure (the vehicle's body axes x/y/z are
red/green/blue as in robotics viewers, the quaternion scalar part grey; each
switching term has its own colour, reused for the event it triggers).  In a
comparison the runs differ by line style, never by colour, so a signal keeps
its colour.  Event times (:mod:`flightlog.report.marks`) are drawn as thin
vertical lines, lettered as in the paper's Fig. 16 (a: tossing detected, b: free
fall detected, c: recovery achieved; d: crash, g: soft ground contact, l:
landed, r: reset, !: anomaly), the log's own mode changes and messages as
dotted lines with their text; texts that would collide are stacked or dropped,
never overlapped.  Data gaps are hatched and break the lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure
from matplotlib.legend_handler import HandlerTuple
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.text import Annotation
from matplotlib.transforms import blended_transform_factory

from controller import Trace
from flightlog.report.marks import (
    EVENT_KINDS,
    SIGNAL_COLOURS,
    EventMark,
)

COMPONENT = {"w": "#5f5f5f", "x": "#d62728", "y": "#2ca02c", "z": "#1f77b4"}
"""Quaternion / vector components: scalar grey, x red, y green, z blue."""

SIGNAL = {
    "acc_norm": "#303030",
    **SIGNAL_COLOURS,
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

RUN_STYLES = ("-", "-.")
"""Line style of run A and run B in a comparison (colours stay per signal)."""

DESIRED_STYLES = ("--", ":")
"""Line style of a desired (reference) signal for run A and run B: with :data:`RUN_STYLES`
four different styles, so a run-B signal never looks like run A's reference."""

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


def _shade(ax: Axes, spans: Sequence[tuple[float, float]], **style: Any) -> None:
    """Full-height bands over the time intervals ``spans``: one artist per axis."""
    if not spans:
        return
    verts = [[(a, 0.0), (a, 1.0), (b, 1.0), (b, 0.0)] for a, b in spans]
    coll = PolyCollection(verts, transform=ax.get_xaxis_transform(), linewidths=0.0, **style)
    ax.add_collection(coll, autolim=False)


def shade_free_falls(ax: Axes, trace: Trace, run: int = 0) -> None:
    """Shade every free fall (:data:`controller.MIN_FREE_FALL` or longer)."""
    _shade(
        ax,
        trace.events.free_falls,
        facecolors=SIGNAL["gamma_a"],
        alpha=0.13 if run == 0 else 0.08,
        zorder=0.5,
    )


GAP_COLOUR = "#d9d9d9"
"""Fill of a data gap (no samples): the lines break there."""


def shade_gaps(ax: Axes, gaps: Sequence[tuple[float, float]]) -> None:
    """Hatch the time intervals without data."""
    _shade(ax, gaps, facecolors="none", edgecolors=GAP_COLOUR, hatch="////", zorder=0.4)


BUSY_EVENTS = 24
"""With more event lines than this in a figure they are drawn fainter and thinner."""

LETTER_ROW = 11.0
"""Height of one row of event letters above an axis [pt]."""

LETTER_WIDTH = 13.0
"""Horizontal room one event letter needs [pt]; closer letters go to the next row."""


LOG_EVENT_STYLE = (0, (1.0, 2.0))
"""Line style of a log's own events (mode changes, messages): dotted, whatever the run."""

LABEL_CHAR = 5.2
"""Width of one character of a log event's label [pt] (fontsize 8)."""

MAX_LABEL = 22
"""A log event's label is cut to this many characters in a figure (the page lists it whole)."""


def _vlines(axes: Sequence[Axes], marks: Sequence[EventMark]) -> None:
    groups: dict[tuple[str, int, bool], list[float]] = {}
    for m in marks:
        groups.setdefault((m.colour, m.run, m.letter == ""), []).append(m.t)
    busy = len(marks) > BUSY_EVENTS  # many deployments: fainter lines keep the data readable
    alpha, lw = (0.4, 0.6) if busy else (0.85, 0.9)
    for ax in axes:
        for (colour, run, logged), ts in groups.items():  # one artist per colour and run
            ax.vlines(
                ts,
                0.0,
                1.0,
                transform=ax.get_xaxis_transform(),
                colors=colour,
                lw=lw * (1.6 if colour == EVENT_KINDS["crash"][1] else 1.0),
                linestyles=cast(Any, LOG_EVENT_STYLE if logged else RUN_STYLES[run]),
                alpha=alpha,
                zorder=1.5,
            )


def _place(
    ax: Axes, items: Sequence[tuple[float, str, str, bool]], first_row: int, n_rows: int
) -> int:
    """Texts above ``ax`` at times ``t``, in the order given, each in the lowest free row.

    ``items``: ``(t, text, colour, bold)``; an item that overlaps a placed text in
    every row is left out.  Returns the rows used.
    """
    x0, x1 = ax.get_xlim()
    span = (x1 - x0) or 1.0
    width_pt = ax.get_position().width * ax.get_figure().get_figwidth() * 72.0  # type: ignore[union-attr]
    placed: list[list[tuple[float, float]]] = [[] for _ in range(n_rows)]  # per row, fractions
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    used = 0
    notes: list[Annotation] = []
    extremes: dict[tuple[int, str, bool], list[Annotation]] = {}  # leftmost, rightmost
    for t, text, colour, bold in items:
        f = (t - x0) / span
        if not 0.0 <= f <= 1.0:
            continue
        half = (LETTER_WIDTH if bold else LABEL_CHAR * (len(text) + 1)) / 2 / max(width_pt, 1.0)
        lo, hi = f - half, f + half
        row = next(
            (r for r in range(n_rows) if all(hi <= a or lo >= b for a, b in placed[r])), None
        )
        if row is None:
            continue
        placed[row].append((lo, hi))
        used = max(used, row + 1)
        note = ax.annotate(
            text,
            xy=(t, 1.0),
            xycoords=trans,
            xytext=(0.0, 2.0 + LETTER_ROW * (first_row + row)),
            textcoords="offset points",
            ha="center",
            va="bottom",
            color=colour,
            fontsize=10 if bold else 8,
            fontweight="bold" if bold else "normal",
            annotation_clip=False,
        )
        notes.append(note)
        ends = extremes.setdefault((row, text, bold), [note, note])
        for i, better in ((0, t < ends[0].xy[0]), (1, t > ends[1].xy[0])):
            if better:
                ends[i] = note
    _layout_only_extremes(notes, extremes)
    return used


def _layout_only_extremes(
    notes: Sequence[Annotation], extremes: dict[tuple[int, str, bool], list[Annotation]]
) -> None:
    """Leave out of the layout every placed text but the leftmost and rightmost of each
    text in each row.

    The same text in the same row has the same box, shifted by its time, so the
    union of the boxes, which is all the constrained layout reads, is that of those
    two: the layout and the figure stay exactly the same, and the layout no longer
    measures the ~90 letters of a busy log (bench_replay.py, figures stage: the
    letters were about a third of the layout's time).
    """
    keep = {id(note) for ends in extremes.values() for note in ends}
    for note in notes:
        if id(note) not in keep:
            note.set_in_layout(False)


LETTER_PRIORITY = ("crash", "launch", "free_fall", "recovery", "landing", "contact", "reset")
"""Kinds whose letters are placed first (the paper's a/b/c and the crash); the rest
(anomalies) fill the room left."""


def draw_events(
    axes: Sequence[Axes], marks: Sequence[EventMark], letters_on: Axes | None = None
) -> None:
    """Vertical lines for ``marks`` on every axis; letters and log labels above ``letters_on``.

    Letters go in up to three rows just above the axis (the paper's a/b/c and
    the crash first, anomalies in the room left), the log's mode and message
    labels in up to two rows above them; one that would touch a placed text in
    every row is left out (its line stays).
    """
    _vlines(axes, marks)
    if letters_on is None or not marks:
        return
    ax = letters_on
    rank = {k: i for i, k in enumerate(LETTER_PRIORITY)}
    ordered = sorted(
        (m for m in marks if m.letter), key=lambda m: (rank.get(m.kind, len(rank)), m.t)
    )
    letters = [(m.t, m.letter, m.colour, True) for m in ordered]
    labels = [
        (m.t, m.label[:MAX_LABEL] + ("…" if len(m.label) > MAX_LABEL else ""), m.colour, False)
        for m in marks
        if not m.letter
    ]
    rows = _place(ax, letters, 0, 3)
    rows += _place(ax, labels, rows, 2)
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
        kinds.setdefault(m.kind, []).append(m)
    for kind in (k for k in EVENT_KINDS if k in kinds):
        ms = kinds[kind]
        if not ms[0].letter:
            text = ms[0].meaning
            handles.append(
                Line2D([], [], color=ms[0].colour, lw=0.9, ls=LOG_EVENT_STYLE, label=text)
            )
            continue
        letters = ", ".join(sorted({m.letter for m in ms}))
        meaning = ms[0].meaning.split(": ", 1)[1]
        handles.append(Line2D([], [], color=ms[0].colour, lw=0.9, label=f"{letters}: {meaning}"))
    return handles


def gap_handle() -> Patch:
    """Legend entry of the hatched data gaps."""
    return Patch(facecolor="none", edgecolor=GAP_COLOUR, hatch="////", lw=0, label="no data (gap)")


def run_handles(labels: Sequence[str]) -> list[Any]:
    """Legend entries naming the runs of a comparison by their line style."""
    if len(labels) < 2:
        return []
    return [
        Line2D([], [], color="#303030", ls=RUN_STYLES[k], label=f"{lab} ({name})")
        for k, (lab, name) in enumerate(zip(labels, ("solid", "dash-dot"), strict=False))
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
    so nothing global is left open; after saving, the figure lets go of its
    axes and artists (:func:`_release`).
    """
    out = []
    try:
        fig.set_dpi(DPI)
        if not isinstance(fig.canvas, FigureCanvasAgg):
            # The layout then measures the text with the renderer that draws the PNG, so
            # the PNG finds every text's size in matplotlib's cache (it is keyed by renderer).
            FigureCanvasAgg(fig)
        engine = fig.get_layout_engine()
        if engine is not None:
            engine.execute(fig)
            # No engine at all, not "none": matplotlib's placeholder for "none" still makes
            # savefig draw the whole figure once without rendering before it renders it
            # (a third of a figure's time); with None it renders once.
            fig.set_layout_engine(None)
            if fig.get_layout_engine() is not None:  # an rc asks for a layout: keep it off
                fig.set_layout_engine("none")
        for fmt in formats:
            path = directory / f"{name}.{fmt}"
            extra: dict[str, Any] = {"pil_kwargs": {"compress_level": 3}} if fmt == "png" else {}
            fig.savefig(path, format=fmt, dpi=DPI, metadata=_metadata(fmt), **extra)
            out.append(path)
    finally:
        _release(fig)
    return out


def _release(fig: Figure) -> None:
    """Detach every axes and artist from a saved ``fig``, so that they are freed with it.

    Not :meth:`~matplotlib.figure.Figure.clear`: that resets each axes before removing
    it, building new ticks, spines and patches only to throw them away (about 5 % of a
    report's drawing time, bench_replay.py's README row).
    """
    for ax in tuple(fig.axes):
        fig.delaxes(ax)
    for artists in (fig.artists, fig.lines, fig.patches, fig.texts, fig.images, fig.legends):
        artists.clear()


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
