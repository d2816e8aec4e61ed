"""The report page: one self-contained ``index.html``.

Everything is inside the file: the figures as base64 PNG, the style sheet
inline, no scripts, no links to other files or the network, so the page can
be mailed or archived alone.  Sections: the input(s) and their SHA-256, the
events (a crash first; the log's own mode changes and messages), for the paper's
two throws the paper-vs-run table (:mod:`flightlog.report.paper_check`), the
metrics table (side by side for a comparison), warnings and notes (a crash first,
then the anomalies, then the log's warnings),
the figures with captions, the parameters (differences first in a
comparison), the conversions made on import.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightlog.log.verdict import log_verdict
from flightlog.report import paper_check
from flightlog.report.context import ReportContext, Run
from flightlog.report.metrics import Metric
from flightlog.run import sensitivity
from flightlog.run.outcome import OPEN_LOOP_OUTCOME, UNKNOWN_GROUND

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 0 auto;
       max-width: 1180px; padding: 0 1.2rem 3rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.5rem; margin-top: 1.4rem; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #ddd; padding-bottom: .2rem; margin-top: 2rem; }
h3 { font-size: 1.05rem; margin-bottom: .3rem; }
table { border-collapse: collapse; font-size: .9rem; margin: .4rem 0 1rem; }
th, td { border: 1px solid #ddd; padding: .25rem .6rem; text-align: left; vertical-align: top; }
th { background: #f4f4f4; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.diff td { background: #fff6e0; }
code, .mono { font-family: ui-monospace, 'SFMono-Regular', Menlo, monospace; font-size: .85rem; }
figure { margin: 1rem 0 2rem; }
figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: .9rem; color: #444; margin-top: .3rem; }
.note { background: #f3f6fb; border-left: 4px solid #7aa7d8; padding: .4rem .8rem; }
.warn { background: #fff4e5; border-left: 4px solid #e59b2e; padding: .4rem .8rem; }
pre { background: #f7f7f7; padding: .5rem .8rem; overflow-x: auto; font-size: .85rem; }
details { margin: .4rem 0 1rem; }
"""


@dataclass(frozen=True)
class FigureEntry:
    """A figure as the page shows it: heading, caption, PNG bytes and the files written."""

    name: str
    title: str
    caption: str
    png: bytes | None
    files: tuple[str, ...] = ()
    skipped: str | None = None


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Nested parameters as ``{"gains.alpha_a": "4.905", ...}``."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, key + "."))
        elif isinstance(v, float):
            out[key] = f"{v:.6g}"
        elif isinstance(v, list | tuple):
            out[key] = (
                "[" + ", ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v) + "]"
            )
        else:
            out[key] = str(v)
    return out


def _input_file(md: Mapping[str, Any]) -> str:
    """The log replayed, or for a simulated run its scenario and seed."""
    if md.get("source"):
        return Path(str(md["source"])).name
    scenario = md.get("scenario")
    if isinstance(scenario, Mapping):
        where = Path(str(md["scenario_file"])).name if md.get("scenario_file") else "built-in"
        return f"simulated: scenario {scenario.get('name', '?')} ({where}), seed {md.get('seed')}"
    return "unknown"


def _input_sha(md: Mapping[str, Any]) -> str:
    """The input's SHA-256, the scenario file's for a simulated run."""
    if md.get("source_sha256"):
        return str(md["source_sha256"])
    if md.get("scenario_sha256"):
        return f"{md['scenario_sha256']} (scenario file)"
    if isinstance(md.get("scenario"), Mapping):
        return "none: a built-in scenario (its values are in the Trace's metadata)"
    return "not recorded"


def contender_name(md: Mapping[str, Any]) -> str | None:
    """The throw-mode contender that flew a run (``ardupilot-throw``), None for the paper's."""
    c = md.get("contender")
    if isinstance(c, Mapping):
        return str(c.get("contender") or c.get("name") or "contender")
    return str(c) if isinstance(c, str) else None


def _controller_name(md: Mapping[str, Any]) -> str:
    name = contender_name(md)
    if name is not None:
        return f"contender {name} (not the paper's controller)"
    return f"variant {md.get('variant', '—')}"


_INPUT_FIELDS = (
    ("input file", _input_file),
    ("input SHA-256", _input_sha),
    ("format", lambda md: md.get("format", "—")),
    ("mode", lambda md: md.get("mode", "—")),
    ("controller", lambda md: _controller_name(md)),
    ("actuator scaling", lambda md: md.get("scaling", "—")),
    ("controller rate", lambda md: "IMU samples" if md.get("rate") is None else f"{md['rate']} Hz"),
    ("Trace file", lambda md: Path(str(md["trace_file"])).name if md.get("trace_file") else "—"),
    ("Trace SHA-256", lambda md: md.get("trace_sha256", "—")),
)


def _inputs(ctx: ReportContext) -> str:
    head = "<tr><th></th>" + "".join(f"<th>{_e(lab)}</th>" for lab in ctx.labels) + "</tr>"
    rows = []
    for name, get in _INPUT_FIELDS:
        vals = [str(get(r.trace.metadata)) for r in ctx.runs]
        if name.startswith("Trace") and all(v == "—" for v in vals):
            continue
        rows.append(
            f"<tr><th>{_e(name)}</th>"
            + "".join(f"<td class='mono'>{_e(v)}</td>" for v in vals)
            + "</tr>"
        )
    ticks = "".join(f"<td class='num'>{len(r.trace)}</td>" for r in ctx.runs)
    return f"<table>{head}{''.join(rows)}<tr><th>ticks</th>{ticks}</tr></table>"


def _events(ctx: ReportContext) -> str:
    parts = []
    for run in ctx.runs:
        title = f"<h3>{_e(run.label)}</h3>" if ctx.compare else ""
        ev = run.trace.events
        head = ev.headline()
        verdict = log_verdict(run.trace)
        lines = ev.summary(thrown=verdict is None or verdict.is_throw).splitlines()
        crash = ""
        if head is not None:  # the crash first, in bold; the rest below
            crash, lines = f"<p class='warn'><b>{_e(head)}</b></p>", lines[1:]
        parts.append(f"{title}{crash}<pre>{_e(chr(10).join(lines))}</pre>{_log_events(run)}")
    return "".join(parts)


def _verdicts(ctx: ReportContext) -> str:
    """The report's first line: what each run's log shows, and whose outcome is shown."""
    parts = []
    for run in ctx.runs:
        who = f"[{_e(run.label)}] " if ctx.compare else ""
        v = log_verdict(run.trace)
        if v is not None:
            parts.append(f"<p class='verdict'><b>{who}{_e(v.headline())}</b></p>")
        if run.trace.metadata.get("mode") == "open-loop":
            parts.append(f"<p class='note'>{who}outcome: {_e(OPEN_LOOP_OUTCOME)}.</p>")
    return "".join(parts)


def _log_events(run: Run) -> str:
    """The log's own mode changes and messages, as a table (none: nothing)."""
    if not run.log_events:
        return ""
    rows = "".join(
        f"<tr><td class='num'>{e.t:.3f}</td><td>{_e(e.kind)}</td><td>{_e(e.text)}</td>"
        f"<td class='num'>{'' if e.code is None else e.code}</td></tr>"
        for e in run.log_events
    )
    return (
        f"<details open><summary>{len(run.log_events)} event(s) the log records</summary>"
        "<table><tr><th>t [s]</th><th>kind</th><th>text</th><th>code</th></tr>"
        f"{rows}</table></details>"
    )


def _metrics(ctx: ReportContext, metrics: Sequence[Sequence[Metric]]) -> str:
    head = (
        "<tr><th>metric</th>"
        + "".join(f"<th>{_e(lab)}</th>" for lab in ctx.labels)
        + "<th>unit</th></tr>"
    )
    rows = []
    for i, m in enumerate(metrics[0]):
        cells = "".join(f"<td class='num'>{_e(ms[i].text())}</td>" for ms in metrics)
        rows.append(f"<tr><td>{_e(m.label)}</td>{cells}<td>{_e(m.unit)}</td></tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def _paper(ctx: ReportContext) -> str:
    """The paper-vs-run table of each run that flew one of the paper's two throws, with the
    kind of each row (input or result) and, for a closed-loop run, the hardware sensitivity."""
    parts = []
    for run in ctx.runs:
        if contender_name(run.trace.metadata) is not None:
            continue  # the paper's claims are about the paper's controller, not a contender's
        rows = paper_check.check(run.trace, run.trajectory)
        if rows is None:
            continue
        title = f"<h3>{_e(run.label)}</h3>" if ctx.compare else ""
        body = "".join(
            f"<tr><td>{_e(r.claim.quantity)}</td><td>{_e(r.claim.paper)}</td>"
            f"<td>{_e(r.claim.source)}</td><td>{_e(r.claim.tolerance)}</td>"
            f"<td>{_e(r.claim.kind)}</td><td>{_e(r.run)}</td><td>{_e(r.verdict)}</td></tr>"
            for r in rows
        )
        head = (
            "<tr><th>quantity</th><th>paper</th><th>source</th><th>held to</th>"
            "<th>kind</th><th>this run</th><th>within</th></tr>"
        )
        note = (
            "<p>An <i>input</i> row is set by the scenario or the airframe (a match shows the "
            "script, not the dynamics); a <i>result</i> row is produced by the closed loop, "
            "flight claims measured from the release to the handover on the plant's truth.</p>"
        )
        parts.append(f"{title}{note}<table>{head}{body}</table>")
        trials = sensitivity.of_trace(run.trace)
        if trials:
            items = "".join(f"<li>{_e(line)}</li>" for line in sensitivity.summary_lines(trials))
            parts.append(
                "<h3>Hardware sensitivity</h3><p>The same throw (same seed) re-flown with one "
                "input moved (* the value in force; times from the end of the free fall to "
                "the handover):</p>"
                f"<ul>{items}</ul>"
            )
    return "".join(parts)


def _notes(ctx: ReportContext, figures: Sequence[FigureEntry]) -> str:
    """Crashes first, then anomalies, the log's warnings, and notes."""
    crashes, items = [], []
    for k, run in enumerate(ctx.runs):
        who = f"[{_e(run.label)}] " if ctx.compare else ""
        ev = run.trace.events
        head = ev.headline()
        if head is not None:
            crashes.append(f"<li class='warn'><b>{who}{_e(head)}</b></li>")
        for a in ev.anomalies:
            items.append(f"<li class='warn'>{who}anomaly at {a.t:.3f} s, {_e(a.kind)}: "
                         f"{_e(a.text)}</li>")  # fmt: skip
        for w in run.trace.metadata.get("warnings", []) or []:
            items.append(f"<li class='warn'>{who}{_e(w)}</li>")
        if ev.ground is None:
            items.append(f"<li class='note'>{who}ground contact: {_e(UNKNOWN_GROUND)}.</li>")
        if k == 0 and not run.trace.metadata.get("params"):
            items.append(
                f"<li class='note'>{who}the Trace carries no parameters; Table I defaults "
                "are assumed for the thresholds drawn.</li>"
            )
    for f in figures:
        if f.skipped:
            items.append(f"<li class='note'>{_e(f.title)}: not drawn, {_e(f.skipped)}.</li>")
    items = crashes + items
    if not items:
        return "<p>None.</p>"
    return "<ul style='list-style:none;padding:0'>" + "".join(items) + "</ul>"


def _figures(figures: Sequence[FigureEntry]) -> str:
    parts = []
    for f in figures:
        if f.png is None:
            continue
        data = base64.b64encode(f.png).decode("ascii")
        files = ", ".join(f"<span class='mono'>{_e(n)}</span>" for n in f.files)
        parts.append(
            f"<figure id='{_e(f.name)}'><h3>{_e(f.title)}</h3>"
            f"<img alt='{_e(f.title)}' src='data:image/png;base64,{data}'>"
            f"<figcaption>{_e(f.caption)} <br>Files: {files}</figcaption></figure>"
        )
    return "".join(parts)


def _parameters(ctx: ReportContext) -> str:
    flat = [flatten(r.trace.metadata.get("params", {}) or {}) for r in ctx.runs]
    keys = list(dict.fromkeys(k for f in flat for k in f))  # the Trace's own order
    if not keys:
        return "<p>Not recorded in the Trace.</p>"

    def row(k: str) -> str:
        vals = [f.get(k, "—") for f in flat]
        cls = " class='diff'" if ctx.compare and len(set(vals)) > 1 else ""
        return (
            f"<tr{cls}><td class='mono'>{_e(k)}</td>"
            + "".join(f"<td class='mono'>{_e(v)}</td>" for v in vals)
            + "</tr>"
        )

    head = "<tr><th>parameter</th>" + "".join(f"<th>{_e(lab)}</th>" for lab in ctx.labels) + "</tr>"
    if not ctx.compare:
        return f"<table>{head}{''.join(row(k) for k in keys)}</table>"
    diff = [k for k in keys if len({f.get(k, "—") for f in flat}) > 1]
    same = [k for k in keys if k not in diff]
    out = "<h3>Differences</h3>"
    out += (
        f"<table>{head}{''.join(row(k) for k in diff)}</table>"
        if diff
        else "<p>None: both runs used the same parameters.</p>"
    )
    out += f"<details><summary>All {len(same)} shared parameters</summary><table>{head}"
    return out + "".join(row(k) for k in same) + "</table></details>"


def _conversions(ctx: ReportContext) -> str:
    parts = []
    for run in ctx.runs:
        md = run.trace.metadata
        conv = md.get("conversions") or []
        topics = md.get("topic_map") or {}
        title = f"<h3>{_e(run.label)}</h3>" if ctx.compare else ""
        body = "".join(f"<li>{_e(c)}</li>" for c in conv) or "<li>none recorded</li>"
        tm = "".join(
            f"<tr><td>{_e(k)}</td><td class='mono'>{_e(v)}</td></tr>" for k, v in topics.items()
        )
        parts.append(
            f"{title}<ul>{body}</ul>"
            + (f"<table><tr><th>stream</th><th>from</th></tr>{tm}</table>" if tm else "")
        )
    return "".join(parts)


def render_html(
    ctx: ReportContext,
    figures: Sequence[FigureEntry],
    metrics: Sequence[Sequence[Metric]],
    title: str,
) -> str:
    """The whole page as a string."""
    toc = " · ".join(
        f"<a href='#{_e(f.name)}'>{_e(f.title)}</a>" for f in figures if f.png is not None
    )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_e(title)}</h1>{_verdicts(ctx)}"
        "<p class='note'><a href='interactive.html'>Interactive view</a>: zoom into any figure.</p>"
        f"<h2>Input</h2>{_inputs(ctx)}"
        f"<h2>Events</h2>{_events(ctx)}"
        + (f"<h2>Paper vs this run</h2>{paper}" if (paper := _paper(ctx)) else "")
        + f"<h2>Metrics</h2>{_metrics(ctx, metrics)}"
        f"<h2>Warnings and notes</h2>{_notes(ctx, figures)}"
        f"<h2>Figures</h2><p class='mono'>{toc}</p>{_figures(figures)}"
        f"<h2>Parameters</h2>{_parameters(ctx)}"
        f"<h2>Conversions on import</h2>{_conversions(ctx)}"
        "<p style='color:#888;font-size:.8rem'>Written by flightlog.</p>"
        "</body></html>\n"
    )
