"""The summary figures of a batch index: every log's events on one axis, recovery vs free fall.

* :func:`timeline`: one row per log, its length in grey, the launch (purple
  triangle), the first free fall (orange bar) and the recovery (cyan dot), in
  the figures' colours (:data:`flightlog.report.style.SIGNAL`);
* :func:`recovery_scatter`: the recovery time after the launch against the
  duration of the first free fall, one dot per recovered log; logs that
  launched but never recovered are counted in the title.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, cast

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from flightlog.report.style import RC, SIGNAL, save_figure

MAX_ROWS = 80
"""The timeline shows at most this many logs (the first ones, in the table's order)."""


def _val(x: Any) -> float | None:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    return float(x)


def _rows(table: pd.DataFrame) -> list[dict[str, Any]]:
    return cast(list[dict[str, Any]], table.to_dict("records"))


def _labels(paths: list[Path]) -> list[str]:
    """File names, with their folder where two logs share a name (``GT.csv`` of two flights)."""
    names = [p.name for p in paths]
    return [f"{p.parent.name}/{p.name}" if names.count(p.name) > 1 else p.name for p in paths]


def timeline(table: pd.DataFrame) -> Figure:
    """Every log's duration, launch, first free fall and recovery on one time axis."""
    rows = _rows(table)[:MAX_ROWS]
    fig = Figure(figsize=(10.0, 1.4 + 0.28 * len(rows)), layout="constrained")
    ax = fig.add_subplot()
    for i, r in enumerate(rows):
        y = len(rows) - 1 - i
        err = r.get("error")
        if isinstance(err, str) and err:
            ax.text(0.0, y, "  unreadable", va="center", color="#9467bd", fontsize=9)
            continue
        ax.plot([0.0, _val(r.get("duration_s")) or 0.0], [y, y], color="#c8c8c8", lw=3.0)
        start, dur = _val(r.get("free_fall_start_s")), _val(r.get("free_fall_s"))
        if start is not None and dur is not None:
            ax.barh(y, dur, left=start, height=0.55, color=SIGNAL["gamma_a"])
        if (t := _val(r.get("t_launch"))) is not None:
            ax.plot([t], [y], marker="^", color=SIGNAL["gamma_mu"], ms=7, ls="none")
        if (t := _val(r.get("recovery_s"))) is not None:
            ax.plot([t], [y], marker="o", color=SIGNAL["gamma_R"], ms=6, ls="none")
    ax.set_yticks(range(len(rows)), _labels([Path(str(r["log"])) for r in reversed(rows)]))
    ax.set_ylim(-0.7, len(rows) - 0.3)
    ax.set_xlim(left=0.0)
    ax.set_xlabel("time from the log's first sample [s]")
    ax.grid(axis="y", visible=False)
    handles = [
        Line2D([], [], color="#c8c8c8", lw=3.0, label="log"),
        Line2D([], [], marker="^", color=SIGNAL["gamma_mu"], ls="none", label="launch (γ_μ ≥ 0.5)"),
        Line2D([], [], color=SIGNAL["gamma_a"], lw=6.0, label="first free fall (≥ 0.1 s)"),
        Line2D(
            [], [], marker="o", color=SIGNAL["gamma_R"], ls="none", label="recovery (γ_R ≥ 0.5)"
        ),
    ]
    fig.legend(handles=handles, loc="outside upper center", ncols=4, frameon=False)
    return fig


def recovery_scatter(table: pd.DataFrame) -> Figure:
    """Recovery time after launch against the first free fall's duration, one dot per log."""
    rows = _rows(table)
    pts = [(_val(r.get("free_fall_s")), _val(r.get("recovery_after_launch_s")), r) for r in rows]
    done = [(x, y) for x, y, _ in pts if x is not None and y is not None]
    never = sum(
        1
        for r in rows
        if _val(r.get("t_launch")) is not None and _val(r.get("t_recovered")) is None
    )
    fig = Figure(figsize=(7.0, 4.6), layout="constrained")
    ax = fig.add_subplot()
    if done:
        arr = np.array(done)
        ax.scatter(arr[:, 0], arr[:, 1], color=SIGNAL["gamma_R"], edgecolor="#303030", s=36)
    ax.set_xlabel("duration of the first free fall [s]")
    ax.set_ylabel("recovery after launch [s]")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_title(
        f"{len(done)} logs recovered; {never} launched and never recovered",
        loc="left",
        fontsize=10.5,
    )
    return fig


def summary_figures(table: pd.DataFrame, directory: Path) -> list[tuple[str, bytes]]:
    """Draw both figures as PNG into ``directory``; ``(caption, PNG bytes)`` for the page."""
    out = []
    specs = (
        ("summary_timeline", timeline, "Events of every log on its own time axis."),
        ("summary_recovery", recovery_scatter, "Recovery time after launch against free fall."),
    )
    for name, draw, caption in specs:
        with matplotlib.rc_context(cast(Any, RC)):
            (path,) = save_figure(draw(table), directory, name, ("png",))
        out.append((caption, path.read_bytes()))
    return out
