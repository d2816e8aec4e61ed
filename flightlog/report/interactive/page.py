"""The page around the interactive plots: how to use it, what it carries, the zoom bar, styles.

* :func:`intro`: the note at the top (how to zoom, pan, hover, hide; at what
  resolution each run is carried; the figures left out and why);
* :func:`nav`: the sticky bar of zoom buttons (whole log, the first free fall as
  the zoomed figure shows it) and the list of every event, and the status line
  the page's script fills in;
* :data:`CSS`: the page's styles, those of ``index.html`` where they overlap.
"""

from __future__ import annotations

import html
from collections.abc import Sequence

from flightlog.report.context import ReportContext
from flightlog.report.figures.switching import zoom_span
from flightlog.report.interactive.data import RunData


def nav(ctx: ReportContext) -> str:
    """Zoom buttons (whole log, first free fall) and the list of events."""
    buttons = [f"<button data-zoom='{ctx.t0},{ctx.t1}'>whole log</button>"]
    span = zoom_span(ctx)
    if span is not None:
        buttons.append(f"<button data-zoom='{span[0]},{span[1]}'>first free fall</button>")
    options = ["<option value=''>go to an event…</option>"]
    entries: list[tuple[float, str, float, float]] = []
    for m in ctx.marks:
        if m.kind == "message":
            continue  # logs can hold thousands; their lines and hovers are on the plots
        who = f" [{ctx.labels[m.run]}]" if ctx.compare else ""
        if m.kind == "free_fall":
            b = next((e for s, e in ctx.runs[m.run].trace.events.free_falls if s == m.t), m.t)
            text = f"{m.letter}  free fall {m.t:.3f} to {b:.3f} s ({b - m.t:.3f} s){who}"
            entries.append((m.t, text, m.t - 0.5, b + 0.5))
            continue
        what = m.label or m.meaning.split(": ", 1)[-1]
        pad = 2.0 if m.kind == "mode" else 1.0
        head = f"{m.letter}  " if m.letter else f"{m.kind} "
        entries.append((m.t, f"{head}{what} at {m.t:.3f} s{who}", m.t - pad, m.t + pad))
    for _, text, a, b in sorted(entries):
        options.append(
            f"<option value='{max(a, ctx.t0)},{min(b, ctx.t1)}'>{html.escape(text)}</option>"
        )
    return (
        "<div class='nav'>zoom: "
        + " ".join(buttons)
        + f" <select id='fl-events'>{''.join(options)}</select>"
        + " <span id='fl-status' class='mono'></span></div>"
    )


CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 0 auto;
       max-width: 1260px; padding: 0 1.2rem 3rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.5rem; margin-top: 1.4rem; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #ddd; padding-bottom: .2rem; margin-top: 2rem; }
p.caption { font-size: .9rem; color: #444; margin: .2rem 0 .6rem; max-width: 980px; }
.nav { position: sticky; top: 0; z-index: 10; background: #fafafa; border-bottom: 1px solid #ddd;
       padding: .45rem .6rem; font-size: .9rem; }
.nav button, .nav select { font-size: .85rem; margin-right: .3rem; }
.nav select { max-width: 30rem; }
.mono { font-family: ui-monospace, 'SFMono-Regular', Menlo, monospace; font-size: .8rem;
        color: #555; }
.note { background: #f3f6fb; border-left: 4px solid #7aa7d8; padding: .4rem .8rem;
        font-size: .9rem; }
canvas#fl-traj { border: 1px solid #eee; cursor: grab; }
"""


def intro(ctx: ReportContext, datas: Sequence[RunData], skipped: Sequence[tuple[str, str]]) -> str:
    """How to use the page, what resolution it carries, and what is left out."""
    lines = [
        "Drag on a plot to zoom in time (every plot follows; the second box tool zooms both axes), "
        "shift-drag or the pan tool to move, the wheel tool to zoom, reset to go back. "
        "Hover a line for its time and value; click a legend entry to hide a line. "
        "<a href='index.html'>Figure report</a>."
    ]
    for k, d in enumerate(datas):
        who = f"{html.escape(ctx.labels[k])}: " if ctx.compare else ""
        if d.full:
            lines.append(f"{who}every sample is in this page ({len(ctx.runs[k].trace)} ticks).")
        else:
            kept = len(d.windows)
            lines.append(
                f"{who}{len(ctx.runs[k].trace)} ticks, shown as min/max envelopes (spikes and free "
                f"falls kept) and sample by sample around {kept} of {d.wanted} event windows"
                + (" (the earliest; the page's size limit)" if kept < d.wanted else "")
                + "."
            )
    for title, reason in skipped:
        lines.append(f"{html.escape(title)}: not drawn, {html.escape(reason)}.")
    return "<p class='note'>" + "<br>".join(lines) + "</p>"
