"""A day's logs at a glance: ``OUT/index.html`` of ``flightlog replay DIR/ --report OUT``.

Every log of the batch gets its own report (figures and ``interactive.html``)
in ``OUT/<name>/``, written by the worker that replayed it
(:func:`log_report`, called from :func:`flightlog.batch.runner.summarise`).  The
index (:func:`write_batch_index`) has one row per log (file, format,
duration, launch, first free fall, recovery, outcome, warnings; an unreadable
log is a row with its error), sortable by any column (click its heading) and
filterable (text, outcome), each row linking to that log's reports, and the
batch's summary figures: the events of every log on one time axis, and the
recovery time against the free-fall duration.  Self-contained like the
reports: styles, script and figures (base64 PNG, also saved beside it) inline.
"""

from __future__ import annotations

import base64
import html
import math
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import pandas as pd

from flightlog.report.metrics import first_fall_after
from sim.outcome import (
    CATEGORIES,
    CRASHED,
    DIVERGED,
    NO_LAUNCH,
    NOT_APPLICABLE,
    NOT_RECOVERED,
    RECOVERED,
    RECOVERED_CRASHED,
)

if TYPE_CHECKING:
    from flightlog.run.replay import ReplayResult

UNREADABLE = "unreadable"
NOT_A_THROW = "not a throw"
RECOVERED_UNKNOWN = "recovered (ground unknown)"
NOT_RECOVERED_UNKNOWN = "not recovered (ground unknown)"

OUTCOMES = (*CATEGORIES, RECOVERED_UNKNOWN, NOT_RECOVERED_UNKNOWN, NOT_A_THROW, UNREADABLE)
"""What became of a log's throw: the sweep's exclusive categories (:data:`sim.outcome.CATEGORIES`)
where the ground's side is known (a simulated log), else recovered or not with the ground
unknown (a real log: an IMU cannot tell a catch from an impact), not a throw (the log's
verdict, :mod:`flightlog.log.verdict`: a powered flight, handling, ...), or unreadable."""

OUTCOME_COLOURS = {
    RECOVERED: "#2ca02c",
    RECOVERED_CRASHED: "#e6a117",
    CRASHED: "#b2182b",
    NOT_RECOVERED: "#d62728",
    NO_LAUNCH: "#7f7f7f",
    DIVERGED: "#000000",
    NOT_APPLICABLE: "#dee2e6",
    RECOVERED_UNKNOWN: "#98df8a",
    NOT_RECOVERED_UNKNOWN: "#ff9896",
    NOT_A_THROW: "#c7c7c7",
    UNREADABLE: "#9467bd",
}


def report_dirs(logs: Sequence[Path], out: Path) -> dict[Path, Path]:
    """Each log's report directory under ``out``: its path below the logs' common folder.

    Folders become ``__`` (``ardupilot/x.bin`` -> ``ardupilot__x.bin``); names
    are made unique.
    """
    if not logs:
        return {}
    parents = [str(p.resolve().parent) for p in logs]
    root = Path(os.path.commonpath(parents)) if len(logs) > 1 else Path(parents[0])
    seen: set[str] = set()
    dirs: dict[Path, Path] = {}
    for p in logs:
        rel = os.path.relpath(p.resolve(), root)
        name = re.sub(r"[^A-Za-z0-9._-]+", "_", rel.replace(os.sep, "__")).strip("._") or "log"
        base, k = name, 2
        while name in seen:
            name, k = f"{base}-{k}", k + 1
        seen.add(name)
        dirs[p] = out / name
    return dirs


def outcome(
    t_launch: float | None,
    recovered: bool,
    error: str | None,
    category: str | None = None,
    verdict: str | None = None,
) -> str:
    """One of :data:`OUTCOMES`: ``category`` when the ground's side is known."""
    if error:
        return UNREADABLE
    if verdict is not None and verdict != "throw":
        return NOT_A_THROW
    if category:
        return category
    if t_launch is None:
        return NO_LAUNCH
    return RECOVERED_UNKNOWN if recovered else NOT_RECOVERED_UNKNOWN


def log_report(result: ReplayResult, directory: Path) -> dict[str, Any]:
    """Write one log's report into ``directory``; the index's extra fields of its row."""
    from flightlog.report.build import write_report
    from flightlog.report.sources import replay_run

    # PNG only and one process per log: the batch already runs the logs in parallel
    write_report([replay_run(result)], directory, formats=("png",), workers=1)
    from flightlog.run.outcome import run_outcome

    ev = result.trace.events
    fall = first_fall_after(result.trace, ev.t_launch)
    t0 = ev.t_launch
    out = run_outcome(result.trace)
    thrown = out["verdict"] in (None, "throw")  # a non-throw's handover is no recovery
    rec = None if t0 is None or not thrown else next((t for t in ev.recoveries if t >= t0), None)
    return {
        "report": directory.name,
        "free_fall_start_s": None if fall is None else fall[0],
        "free_fall_s": None if fall is None else fall[1] - fall[0],
        "recovery_s": rec,
        "recovery_after_s": None if rec is None or t0 is None else rec - t0,
        "outcome": outcome(t0, bool(out["recovered"]), None, out.get("category"), out["verdict"]),
    }


def _num(x: Any) -> float | None:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    return float(x)


def _cell(x: Any, digits: int = 3) -> str:
    v = _num(x)
    if v is None:
        return "<td class='num' data-sort=''>—</td>"
    return f"<td class='num' data-sort='{v!r}'>{v:.{digits}f}</td>"


def _e(x: object) -> str:
    return html.escape(str(x), quote=True)


def _text(x: Any) -> str | None:
    """A string cell, or None for a missing one (pandas fills missing cells with NaN)."""
    return x if isinstance(x, str) and x else None


def _recovery(r: dict[str, Any]) -> tuple[float | None, float | None]:
    """First recovery at or after the launch and its delay [s] (the report's, else the table's)."""
    if "recovery_s" in r and r.get("report"):
        return _num(r.get("recovery_s")), _num(r.get("recovery_after_s"))
    return _num(r.get("t_recovered")), _num(r.get("recovery_after_launch_s"))


def _outcome(r: dict[str, Any]) -> str:
    launch = _num(r.get("t_launch"))
    recovered = _recovery(r)[0] is not None
    return _text(r.get("outcome")) or outcome(
        launch, recovered, _text(r.get("error")), _text(r.get("category")), _text(r.get("verdict"))
    )


def _row(r: dict[str, Any], root: str) -> str:
    error = _text(r.get("error"))
    out = _outcome(r)
    name = os.path.relpath(str(r["log"]), root) if root else Path(str(r["log"])).name
    if r.get("report") and not error:
        link = _e(r["report"])
        file_cell = (
            f"<a href='{link}/interactive.html'>{_e(name)}</a> "
            f"<a class='small' href='{link}/index.html'>figures</a>"
        )
    else:
        file_cell = _e(name)
    warnings = str(r.get("warning_text") or "")
    n_warn = int(_num(r.get("warnings")) or 0)
    warn_cell = (
        f"<td class='num' data-sort='{n_warn}' title='{_e(warnings)}'>{n_warn}"
        + (f"<details><summary></summary>{_e(warnings)}</details>" if warnings else "")
        + "</td>"
    )
    ff = _num(r.get("free_fall_start_s"))
    return (
        f"<tr data-outcome='{_e(out)}'><td data-sort='{_e(r['log'])}' title='{_e(r['log'])}'>"
        f"{file_cell}</td><td>{_e(_text(r.get('format')) or '—')}</td>"
        + _cell(r.get("duration_s"), 2)
        + _cell(r.get("t_launch"))
        + _cell(ff)
        + _cell(r.get("free_fall_s"))
        + "".join(_cell(x) for x in _recovery(r))
        + f"<td data-sort='{_e(out)}'><span class='o' style='background:"
        f"{OUTCOME_COLOURS[out]}'></span>{_e(out)}</td>"
        + warn_cell
        + f"<td class='err'>{_e(error or '')}</td></tr>"
    )


_HEAD = (
    ("file", "the log; its interactive report, and its figure report"),
    ("format", "importer"),
    ("duration [s]", ""),
    ("launch [s]", "first launch detected (γ_μ ≥ 0.5)"),
    ("free fall [s]", "start of the first free fall of at least 0.1 s after the launch"),
    ("fall duration [s]", ""),
    ("recovery [s]", "first recovery (γ_R ≥ 0.5) at or after the launch"),
    ("recovery after launch [s]", ""),
    (
        "outcome",
        "the sweep's categories where the ground is known (simulated logs), else "
        "recovered or not with the ground unknown (real logs), or unreadable",
    ),
    ("warnings", "import warnings (hover or open for the text)"),
    ("error", "why the log could not be replayed"),
)

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 0 auto;
       max-width: 1300px; padding: 0 1.2rem 3rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.5rem; margin-top: 1.4rem; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #ddd; padding-bottom: .2rem; margin-top: 2rem; }
table { border-collapse: collapse; font-size: .88rem; margin: .4rem 0 1rem; }
th, td { border: 1px solid #ddd; padding: .25rem .5rem; text-align: left; vertical-align: top; }
th { background: #f4f4f4; cursor: pointer; user-select: none; white-space: nowrap; }
th.asc::after { content: ' ▲'; } th.desc::after { content: ' ▼'; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
td:first-child, td[data-outcome], #logs td:nth-child(9) { white-space: nowrap; }
td.err { color: #a61b1b; max-width: 28rem; }
a.small { font-size: .8rem; color: #666; }
span.o { display: inline-block; width: .7rem; height: .7rem; border-radius: 50%;
         margin-right: .35rem; vertical-align: middle; }
.controls { margin: .6rem 0; font-size: .9rem; }
.controls input { width: 20rem; }
details { display: inline; } details summary { display: inline; cursor: pointer; }
img { max-width: 100%; height: auto; border: 1px solid #eee; }
"""

_SCRIPT = """
(function () {
  const table = document.getElementById('logs'), body = table.tBodies[0];
  const heads = table.tHead.rows[0].cells;
  Array.from(heads).forEach(function (th, col) {
    th.addEventListener('click', function () {
      const asc = !th.classList.contains('asc');
      Array.from(heads).forEach(h => h.classList.remove('asc', 'desc'));
      th.classList.add(asc ? 'asc' : 'desc');
      const rows = Array.from(body.rows);
      const key = r => r.cells[col].getAttribute('data-sort') ?? r.cells[col].textContent;
      rows.sort(function (a, b) {
        const x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
        if (x === '' && y !== '') return 1;
        if (y === '' && x !== '') return -1;
        const c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(r => body.appendChild(r));
    });
  });
  const text = document.getElementById('filter'), which = document.getElementById('outcome');
  function filter() {
    const q = text.value.toLowerCase(), o = which.value;
    let shown = 0;
    Array.from(body.rows).forEach(function (r) {
      const ok = r.textContent.toLowerCase().includes(q) && (!o || r.dataset.outcome === o);
      r.style.display = ok ? '' : 'none';
      if (ok) shown++;
    });
    document.getElementById('count').textContent = shown + ' of ' + body.rows.length + ' logs';
  }
  text.addEventListener('input', filter);
  which.addEventListener('change', filter);
  filter();
})();
"""


def render_batch_index(
    table: pd.DataFrame, title: str, figures: Sequence[tuple[str, bytes]]
) -> str:
    """The index page of a batch: ``table`` is :func:`flightlog.batch.runner.replay_many`'s."""
    rows = cast(list[dict[str, Any]], table.to_dict("records"))
    counts = {o: 0 for o in OUTCOMES}
    for r in rows:
        counts[_outcome(r)] += 1
    parents = [os.path.dirname(str(r["log"])) or "." for r in rows]
    root = os.path.commonpath(parents) if len({os.path.isabs(p) for p in parents}) == 1 else ""
    summary = ", ".join(f"{n} {o}" for o, n in counts.items() if n)
    head = "".join(f"<th title='{_e(tip)}'>{_e(name)}</th>" for name, tip in _HEAD)
    options = "".join(f"<option value='{_e(o)}'>{_e(o)}</option>" for o in OUTCOMES)
    figs = "".join(
        f"<figure><img alt='{_e(cap)}' src='data:image/png;base64,"
        f"{base64.b64encode(png).decode('ascii')}'><figcaption>{_e(cap)}</figcaption></figure>"
        for cap, png in figures
    )
    return (
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        "<meta name='viewport' content='width=device-width, initial-scale=1'>"
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_e(title)}</h1><p>{len(rows)} logs: {_e(summary)}. Click a heading to sort, "
        "a file name for its interactive report (“figures” for the figure report).</p>"
        "<div class='controls'><input id='filter' type='search' placeholder='filter: any text "
        f"in a row'> <select id='outcome'><option value=''>every outcome</option>{options}"
        "</select> <span id='count'></span></div>"
        f"<table id='logs'><thead><tr>{head}</tr></thead><tbody>"
        + "".join(_row(r, root) for r in rows)
        + f"</tbody></table><h2>Summary figures</h2>{figs}"
        + f"<script>{_SCRIPT}</script>"
        "<p style='color:#888;font-size:.8rem'>Written by flightlog.</p></body></html>\n"
    )


def write_batch_index(table: pd.DataFrame, directory: Path, title: str) -> Path:
    """Write ``index.html`` and the summary figures (PNG) into ``directory``; the index path."""
    from flightlog.batch.figures import summary_figures

    figures = summary_figures(table, directory)
    path = directory / "index.html"
    path.write_text(render_batch_index(table, title, figures), encoding="utf-8")
    return path
