"""``interactive.html`` of a tune report: the trials to explore, in one offline file.

Bokeh with its JavaScript inline, as the replay's interactive report
(:mod:`flightlog.report.interactive.render`): no server, no network.  On the page:

* the convergence plot: hover a trial for its number, share, crashes, medians and
  every parameter value; box-zoom, pan, wheel zoom, reset;
* one plot per searched parameter against the share, all sharing the share axis
  (zoom one, the others follow), log axes for log-uniform ranges; the same hover;
* every trial in a table sortable by any column (click its heading), and the lost
  validation throws with their replay commands.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from bokeh.embed import components
from bokeh.layouts import gridplot
from bokeh.models import ColumnDataSource, HoverTool, Range1d
from bokeh.models.annotations import Span
from bokeh.plotting import figure
from bokeh.resources import Resources

from flightlog.report.interactive.page import CSS
from flightlog.tune.output import LOSSES_SHOWN, replay_command
from flightlog.tune.run import TuneResult

_RESOURCES = Resources(mode="inline", components=["bokeh"])
TOOLS = "box_zoom,pan,wheel_zoom,reset,save"

_SORT = """
(function () {
  const table = document.getElementById('trials'), body = table.tBodies[0];
  const heads = table.tHead.rows[0].cells;
  Array.from(heads).forEach(function (th, col) {
    th.style.cursor = 'pointer';
    th.addEventListener('click', function () {
      const asc = th.dataset.dir !== 'asc';
      Array.from(heads).forEach(h => delete h.dataset.dir);
      th.dataset.dir = asc ? 'asc' : 'desc';
      const rows = Array.from(body.rows);
      const key = r => r.cells[col].textContent;
      rows.sort(function (a, b) {
        const x = key(a), y = key(b), nx = parseFloat(x), ny = parseFloat(y);
        const c = (!isNaN(nx) && !isNaN(ny)) ? nx - ny : x.localeCompare(y);
        return asc ? c : -c;
      });
      rows.forEach(r => body.appendChild(r));
    });
  });
})();
"""


def _source(trials: pd.DataFrame, names: list[str]) -> ColumnDataSource:
    data = {
        "trial": trials["trial"].to_numpy(),
        "share": 100 * trials["share"].to_numpy(dtype=float),
        "crashes": 100 * trials["crashes"].to_numpy(dtype=float),
        "t_rec": trials["median_recovery_time"].to_numpy(dtype=float),
        "z_lost": trials["median_altitude_lost"].to_numpy(dtype=float),
        "feasible": np.where(trials["feasible"], "yes", "no"),
        "colour": np.where(trials["feasible"], "#1f77b4", "#d62728"),
    }
    for k, n in enumerate(names):
        data[f"p{k}"] = trials[n].to_numpy(dtype=float)
    return ColumnDataSource(data)


def _hover(names: list[str]) -> HoverTool:
    tips = [
        ("trial", "@trial"),
        ("recovered and flew on", "@share{0.0} %"),
        ("crashed", "@crashes{0.0} %"),
        ("median recovery", "@t_rec{0.000} s"),
        ("median altitude lost", "@z_lost{0.00} m"),
        ("meets constraints", "@feasible"),
    ]
    tips += [(n, f"@p{k}{{0.0000}}") for k, n in enumerate(names)]  # fmt: skip
    return HoverTool(tooltips=tips)


def render(result: TuneResult, importance: dict[str, float]) -> str:
    """The page's HTML."""
    res = result.study
    trials = res.trials
    names = [p.name for p in result.tune.params]
    src = _source(trials, names)
    lo = max(0.0, 100 * float(trials["share"].min()) - 3)
    hi = min(100.0, 100 * float(trials["share"].max()) + 3)
    y = Range1d(start=lo, end=hi)
    conv = figure(width=900, height=320, tools=TOOLS, y_range=y, x_axis_label="trial",
                  y_axis_label="recovered and flew on [%]")  # fmt: skip
    best = 100 * trials["best_so_far"].to_numpy(dtype=float)
    conv.line(trials["trial"].to_numpy(), best, color="#2ca02c", line_width=2,
              legend_label="best feasible so far")  # fmt: skip
    conv.scatter("trial", "share", source=src, color="colour", size=7, legend_label="trial")
    conv.add_layout(Span(location=100 * res.baseline.share, dimension="width",
                         line_dash="dashed", line_color="#666"))  # fmt: skip
    conv.add_tools(_hover(names))
    conv.legend.location = "bottom_right"
    plots: list[Any] = []
    for k, p in enumerate(result.tune.params):
        f = figure(width=300, height=260, tools=TOOLS, y_range=y, x_axis_label=p.name,
                   x_axis_type="log" if p.log else "linear")  # fmt: skip
        f.scatter(f"p{k}", "share", source=src, color="colour", size=6)
        f.add_tools(_hover(names))
        plots.append(f)
    grid = gridplot(plots, ncols=3)
    script, divs = components({"conv": conv, "grid": grid})
    table = trials.copy()
    table["share"] = (100 * table["share"]).round(2)
    table["crashes"] = (100 * table["crashes"]).round(2)
    table = table.drop(columns=["score", "best_so_far"]).rename(
        columns={"share": "recovered [%]", "crashes": "crashed [%]"}
    )
    lost = result.lost.head(LOSSES_SHOWN)
    cmds = "".join(f"<li><code>{html.escape(replay_command(result.out, int(t)))}</code></li>"
                   for t in lost["throw"])  # fmt: skip
    imp = ", ".join(f"{html.escape(n)} {v:.2f}" for n, v in importance.items()) or "not ranked"
    body = f"""<h1>flightlog tune {html.escape(result.tune_file.name)}: trials</h1>
<p class="note">Drag to zoom (box tool), pan, wheel-zoom, reset; hover a point for the trial's
figures and parameters. Red: the trial breaks a constraint. The dashed line is
{html.escape(result.label)} on the same tuning throws ({100 * res.baseline.share:.1f} %).
<a href="index.html">Figure report</a>.</p>
<h2>Convergence</h2>{divs["conv"]}
<h2>Each parameter against the share</h2><p class="caption">Importance (PED-ANOVA): {imp}.</p>
{divs["grid"]}
<h2>Every trial</h2><p class="caption">Click a heading to sort.</p>
{table.to_html(index=False, table_id="trials", float_format=lambda v: f"{v:.4g}", na_rep="-")}
<h2>Validation throws lost to {html.escape(result.label)}</h2><ul>{cmds or "<li>none</li>"}</ul>"""
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>flightlog tune: trials</title>"
        f"<style>{CSS} table{{border-collapse:collapse}} td,th{{border:1px solid #ccc;"
        "padding:2px 6px;text-align:right;font-size:.85rem}}</style>"
        f"{_RESOURCES.render_js()}</head><body>{body}{script}<script>{_SORT}</script></body></html>"
    )


def write_interactive(result: TuneResult, out: Path, importance: dict[str, float]) -> Path:
    """Write ``interactive.html`` into ``out``; its path."""
    path = out / "interactive.html"
    path.write_text(render(result, importance), encoding="utf-8")
    return path
