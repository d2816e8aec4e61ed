"""The interactive report: ``interactive.html``, every time figure zoomable, in one file.

Bokeh, with its JavaScript inline (:data:`bokeh.resources.INLINE`): the page
needs no server, no network and no other file, so it opens from a mail or an
archive like ``index.html``.  Bokeh rather than Plotly because it is what PX4
Flight Review (the tool PX4 users open first) is built on, so its tools behave
as they expect; because its models let every plot share one time range object,
which is what "zoom one, all follow" is; and because its ``CustomJS`` callbacks
let the page swap the resolution of the data on zoom (:mod:`flightlog.report.interactive.js`),
which long logs need (Plotly's offline bundle is also three times larger).

Bokeh has no 3-D plot.  The trajectory is a small canvas view written for this
page (drag to turn, wheel to zoom; the visible time span is drawn bold): a
WebGL library would add a dependency and megabytes for a polyline, a few
arrows and letters, and linked top/side projections lose the shape of a throw.

What is on the page:

* one section per time figure of :data:`flightlog.report.figures.catalog.FIGURES`
  (:mod:`flightlog.report.interactive.panels`), all time axes one range: box-zoom (x by
  default, both with the second tool), pan, wheel zoom, reset;
* the hover on every line gives its name, the sample's time [s] and value with
  its unit; clicking a legend entry hides the line;
* events from the report's own data (:attr:`ReportContext.marks`, the
  free-fall intervals of the Trace, :attr:`Run.log_events`) as shaded bands
  (free falls), lettered lines (a launch, b free fall, c recovery, and any
  further kinds the marks carry) and grey lines for the log's mode changes and
  messages, each with a hover; a bar of zoom buttons and an event list;
* data decimated for display and at full resolution around the events
  (:mod:`flightlog.report.interactive.data`), dots at the samples when few are in view.
"""

from __future__ import annotations

import html
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from bokeh.document import Document
from bokeh.embed import components
from bokeh.models import ColumnDataSource, CustomJS, HoverTool, Range1d
from bokeh.models.annotations import LabelSet, Legend, LegendItem
from bokeh.models.glyphs import Line, Scatter
from bokeh.models.renderers import GlyphRenderer
from bokeh.plotting import figure
from bokeh.resources import Resources
from bokeh.settings import settings

from flightlog.report.context import ReportContext
from flightlog.report.interactive import js
from flightlog.report.interactive.data import RunData, build_run_data, event_spans
from flightlog.report.interactive.page import CSS, intro, nav
from flightlog.report.interactive.panels import Panel, Section, sections, signal_table
from flightlog.report.interactive.view3d import view3d_html
from flightlog.report.style import SIGNAL

FRAME_WIDTH = 860
"""Width of a plot's data area [px] (legends sit to its right, outside the data)."""

LOG_KINDS = ("mode", "message")
"""Mark kinds that come from the log itself (drawn dotted)."""

MAX_LABEL = 22
"""Mode names longer than this are cut on the plot (the hover has them whole)."""
_RESOURCES = Resources(mode="inline", components=["bokeh"])
"""BokehJS itself, inline (no widgets, tables or MathJax: the page uses none)."""

DOTTED = ("acc_norm", "gamma_a", "gamma_mu", "gamma_R")
"""Signals drawn with a dot at each sample when few samples are in view (as the zoomed figure)."""

TOOLS = "xbox_zoom,box_zoom,xpan,xwheel_zoom,reset,save"


def _events_source(ctx: ReportContext) -> tuple[ColumnDataSource, ColumnDataSource]:
    """Sources of the event lines (every mark of :attr:`ReportContext.marks`) and free-fall bands.

    Lettered events get their letter above the first panel of each section,
    mode changes their name; run B's lines are dashed, the log's own dotted
    (as in the figures); the hover text is the mark's own label.
    """
    lines: dict[str, list[Any]] = {
        k: [] for k in ("t", "colour", "dash", "letter", "label", "text")
    }
    for m in ctx.marks:
        logged = m.kind in LOG_KINDS
        lines["t"].append(m.t)
        lines["colour"].append(m.colour)
        lines["dash"].append("dotted" if logged else ("solid" if m.run == 0 else "dashed"))
        lines["letter"].append(m.letter)
        lines["label"].append(m.label[:MAX_LABEL] if m.kind == "mode" else "")
        what = m.label or m.meaning.split(": ", 1)[-1]
        head = f"{m.kind}: " if logged else (f"{m.letter} " if m.letter else "")
        lines["text"].append(f"{head}{what} ({m.t:.3f} s)")
    falls: dict[str, list[Any]] = {"t0": [], "t1": [], "text": [], "alpha": []}
    for k, run in enumerate(ctx.runs):
        for a, b in run.trace.events.free_falls:
            falls["t0"].append(a)
            falls["t1"].append(b)
            falls["text"].append(f"free fall {a:.3f} to {b:.3f} s ({b - a:.3f} s)")
            falls["alpha"].append(0.16 if k == 0 else 0.09)
    return ColumnDataSource(dict(lines)), ColumnDataSource(dict(falls))


def _run_sources(
    data: RunData,
) -> tuple[ColumnDataSource, list[ColumnDataSource], list[ColumnDataSource]]:
    """The displayed source (first level) and the hidden sources of every level and window."""

    def cds(block: Any) -> ColumnDataSource:
        cols: dict[str, Any] = {"t": block.t}
        cols.update({key: block.values[:, j] for j, key in enumerate(data.columns)})
        return ColumnDataSource(cols)

    levels = [cds(b) for b in data.levels]
    windows = [cds(b) for b in data.windows]
    shown = cds(data.levels[0])
    return shown, levels, windows


def _y_range(panel: Panel, bounds: Sequence[dict[str, tuple[float, float]]]) -> tuple[float, float]:
    """The panel's fixed y range, or its data's (all runs, finite values) with a margin."""
    if panel.y_range is not None:
        return panel.y_range
    spans = [bounds[c.run][c.key] for c in panel.curves] + [(lv.y, lv.y) for lv in panel.levels]
    lo = min((a for a, _ in spans if np.isfinite(a)), default=np.inf)
    hi = max((b for _, b in spans if np.isfinite(b)), default=-np.inf)
    if not np.isfinite(lo):
        return -1.0, 1.0
    if hi - lo < panel.min_span:
        mid = 0.5 * (lo + hi)
        return mid - panel.min_span / 2, mid + panel.min_span / 2
    pad = 0.06 * (hi - lo) if hi > lo else max(abs(hi) * 0.1, 0.5)
    return lo - pad, hi + pad


def _bounds(keys: Sequence[str], values: Any) -> dict[str, tuple[float, float]]:
    """Smallest and largest finite value of each column (NaN when it has none)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN columns
        lo, hi = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
    return {k: (float(lo[j]), float(hi[j])) for j, k in enumerate(keys)}


def _add(p: Any, glyph: Any, source: ColumnDataSource, **renderer: Any) -> GlyphRenderer[Any]:
    """``glyph`` drawn on ``p`` from ``source``, as ``p.line``/``p.scatter`` would, minus
    the selection and muted copies of the glyph that bokeh.plotting makes for every
    line: the page has no selection tool and its legends hide rather than mute, so
    BokehJS's own defaults ("auto") serve.  Each copy is a model built and serialised
    in Python: 10-15 % of the page's time (bench_replay.py, 10 min at 1 kHz).
    """
    r = GlyphRenderer(data_source=source, glyph=glyph, **renderer)
    p.renderers.append(r)
    return r


class _Builder:
    """Builds the plots of one page, sharing the time range, sources and event glyphs."""

    def __init__(
        self, ctx: ReportContext, shown: list[ColumnDataSource], tables: list[Any]
    ) -> None:
        self.ctx = ctx
        self.shown = shown
        self.tables = tables
        self.xr = Range1d(start=ctx.t0, end=ctx.t1, bounds=(ctx.t0, ctx.t1), name="fl-time")
        self.events, self.falls = _events_source(ctx)
        self.lines: list[list[Any]] = [[] for _ in ctx.runs]
        self.visible_cb = CustomJS(code=js.VISIBLE_CALLBACK)

    def _events(self, p: Any, first: bool) -> list[Any]:
        """Free-fall bands and event lines on ``p``; letters and mode names on a section's first."""
        band = p.vstrip(
            x0="t0", x1="t1", source=self.falls, fill_color=SIGNAL["gamma_a"],
            fill_alpha="alpha", line_alpha=0.0,
        )  # fmt: skip
        lines = p.vspan(
            x="t", source=self.events, line_color="colour", line_width=1.2, line_alpha=0.8,
            line_dash="dash",
        )  # fmt: skip
        if first:
            h = p.frame_height
            for y, col, size, style in (
                (h - 16, "letter", "11pt", "bold"),
                (h - 30, "label", "8pt", "normal"),
            ):
                p.add_layout(
                    LabelSet(
                        x="t", y=y, y_units="screen", text=col, source=self.events,
                        text_color="colour", text_font_style=style, text_font_size=size, x_offset=3,
                    )
                )  # fmt: skip
        return [band, lines]

    def plot(self, panel: Panel, width: int, first: bool, bottom: bool) -> Any:
        """One panel: curves with hover and legend, limits, event bands and lines."""
        y0, y1 = _y_range(panel, self.tables)
        p = figure(
            x_range=self.xr,
            y_range=Range1d(start=y0, end=y1),
            frame_width=width,
            frame_height=panel.height,
            tools=TOOLS,
            active_drag="xbox_zoom",
            toolbar_location="right",
            min_border_left=72,
            output_backend="canvas",
        )
        p.toolbar.autohide = True
        p.yaxis.axis_label = panel.ylabel
        p.xaxis.axis_label = "time [s]" if bottom else None
        p.grid.grid_line_alpha = 0.35
        events = self._events(p, first)
        items = []
        hover_renderers: list[Any] = []
        for c in panel.curves:
            src = self.shown[c.run]
            line = _add(
                p,
                Line(x="t", y=c.key, line_color=c.colour, line_width=c.width, line_dash=c.dash),
                src,
                name=c.label,
            )
            if c.key in DOTTED:
                dot = Scatter(x="t", y=c.key, size=4, fill_color=c.colour, line_color=c.colour,
                              hatch_color=c.colour)  # fmt: skip
                dots = _add(p, dot, src, visible=False)
                line.tags = [dots, c.run]
                line.js_on_change("visible", self.visible_cb)
                self.lines[c.run].append(line)
            items.append(LegendItem(label=c.label, renderers=[line]))
            hover_renderers.append(line)
        for lv in panel.levels:
            r: Any = p.hspan(y=[lv.y], line_color=lv.colour, line_dash=lv.dash, line_width=1.0)
            items.append(LegendItem(label=lv.label, renderers=[r]))
        unit = f" {panel.unit}" if panel.unit else ""
        p.add_tools(
            HoverTool(
                renderers=hover_renderers,
                tooltips=[
                    ("", "$name"),
                    ("t", "$snap_x{0.0000} s"),
                    ("value", f"$snap_y{{0.0000}}{unit}"),
                ],
                line_policy="nearest",
                mode="mouse",
            ),
        )
        if first:
            p.add_tools(HoverTool(renderers=events, tooltips=[("event", "@text")], mode="mouse"))
        legend = Legend(
            items=items,
            click_policy="hide",
            label_text_font_size="8.5pt",
            spacing=0,
            padding=4,  # type: ignore[arg-type]  # typed as a Property in bokeh
            margin=4,
            border_line_alpha=0.0,
        )
        p.add_layout(legend, "right")
        return p

    def section(self, sec: Section) -> Any:
        from bokeh.layouts import column, gridplot

        cols = sec.columns
        width = FRAME_WIDTH if cols == 1 else FRAME_WIDTH // 2 - 60
        plots = [
            self.plot(panel, width, i < cols, i >= len(sec.panels) - cols)
            for i, panel in enumerate(sec.panels)
        ]
        if cols == 1:
            return column(*plots)
        return gridplot(
            [plots[i : i + cols] for i in range(0, len(plots), cols)], merge_tools=False
        )


def _components(layouts: dict[str, Any]) -> tuple[str, dict[str, str]]:
    """Bokeh's script and divs, without its model validation (a second walk over every model)."""
    validate = settings.perform_document_validation
    validate.set_value(False)
    try:
        return components(layouts)  # type: ignore[no-any-return]
    finally:
        validate.unset_value()


def _column_order(ctx: ReportContext, key: str) -> int:
    """Trace columns in the Trace's order (so they are copied as slices), derived ones last."""
    cols = ctx.runs[0].trace.columns
    return cols.index(key) if key in cols else len(cols)


def render_interactive(ctx: ReportContext, title: str) -> str:
    """The whole ``interactive.html`` of the report's runs, as a string."""
    secs, skipped = sections(ctx)
    keys = sorted(
        dict.fromkeys(k for s in secs for k in s.keys), key=lambda k: _column_order(ctx, k)
    )
    datas: list[RunData] = []
    tables = []
    for k, run in enumerate(ctx.runs):
        values = signal_table(ctx, k, keys)
        ev = run.trace.events
        spans = event_spans(ev.launches, ev.free_falls, ev.recoveries)
        datas.append(build_run_data(run.trace.time, values, keys, spans))
        tables.append(_bounds(keys, values))
    sources = [_run_sources(d) for d in datas]
    shown = [s[0] for s in sources]
    b = _Builder(ctx, shown, tables)
    layouts = {s.name: b.section(s) for s in secs}
    callback = CustomJS(
        args={
            "xr": b.xr,
            "shown": shown,
            "levels": [s[1] for s in sources],
            "groups": [[blk.group for blk in d.levels] for d in datas],
            "windows": [s[2] for s in sources],
            "lines": b.lines,
            "labels": ctx.labels,
            "px": float(FRAME_WIDTH),
            "sparse_max": js.SPARSE_SAMPLES,
        },
        code=js.RANGE_CALLBACK,
    )
    b.xr.js_on_change("start", callback)
    b.xr.js_on_change("end", callback)
    callback.name = "fl-update"
    doc = Document()
    with doc.models.freeze():  # one recomputation of the model graph, not one per root
        for root in layouts.values():
            doc.add_root(root)
    script, divs = _components(layouts)
    body = [f"<h1>{html.escape(title)}</h1>", intro(ctx, datas, skipped), nav(ctx)]
    for s in secs:
        title_html, caption = html.escape(s.title), html.escape(s.caption)
        body.append(f"<h2 id='{s.name}'>{title_html}</h2><p class='caption'>{caption}</p>")
        body.append(divs[s.name])
    body.append(view3d_html(ctx))
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)} (interactive)</title><style>{CSS}</style>"
        f"{_RESOURCES.render_js()}</head><body data-fl-interactive>"
        + "".join(body)
        + script
        + f"<script>{js.PAGE_SCRIPT}</script><script>{js.VIEW3D_SCRIPT}</script>"
        + "<p style='color:#888;font-size:.8rem'>Written by flightlog.</p></body></html>\n"
    )


def write_interactive(ctx: ReportContext, directory: Path, title: str) -> Path:
    """Write ``interactive.html`` into ``directory``; its path."""
    path = directory / "interactive.html"
    path.write_text(render_interactive(ctx, title), encoding="utf-8")
    return path
