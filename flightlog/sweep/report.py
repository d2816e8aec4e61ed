"""The recovery-envelope report of a sweep: heat maps, distributions, a side-by-side table.

Every throw is in exactly one outcome category (:data:`sim.outcome.CATEGORIES`,
decided by :func:`sim.outcome.classify`, contender-agnostic), and every figure and
table here counts those categories, so their numbers agree and add up to 100 %:

* ``envelope``: the share of "recovered and flew on" against spin magnitude and
  release height, one panel per contender (the recovery envelope), cells
  annotated with their throw counts so thin cells are not over-read;
* ``outcomes``: a stacked bar of every category per contender;
* ``recovery_time`` and ``altitude_lost``: distributions over the throws that
  recovered (both "recovered ..." categories);
* a table per contender: each category's share, the success share with its 95 %
  Wilson interval, median and 90th percentile recovery time, altitude lost, the
  median impact speed of the crashes;
* for a shoot-out (:mod:`flightlog.sweep.shootout`): success per release attitude,
  GPS setting, release speed and spin, side by side with intervals (``regimes``),
  a table of who wins where, and the throws the paper's controller loses and a
  throw-mode contender flies, with the command that replays one.
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.sweep.tally import SUCCESS, categories, wilson
from sim.outcome import CATEGORIES, NOT_APPLICABLE, RECOVERED, RECOVERED_CRASHED

COLOURS = {
    "recovered and flew on": "#2a9d3f",
    "recovered, then crashed": "#f4a261",
    "crashed before recovery": "#d62828",
    "not recovered, no crash": "#e9c46a",
    "no launch detected": "#8d99ae",
    "diverged": "#495057",
    "not applicable": "#dee2e6",
}
"""Bar colour of each outcome category."""
assert tuple(COLOURS) == CATEGORIES


def _with_categories(table: pd.DataFrame) -> pd.DataFrame:
    out = table.copy()
    out["outcome"] = categories(table)
    return out


def summary_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per contender: the share of each outcome category (they add up to 100 %),
    the success share of the throws it can fly (not "not applicable") with its 95 %
    interval, and recovery and impact statistics."""
    table = _with_categories(table)
    rows = []
    for label, g in table.groupby("contender", sort=False):
        n = len(g)
        cat = g["outcome"]
        k = int((cat == SUCCESS).sum())
        n_app = int((cat != NOT_APPLICABLE).sum())
        lo, hi = wilson(k, n_app)
        rec = g[cat.isin([RECOVERED, RECOVERED_CRASHED])]
        row: dict[str, object] = {"contender": label, "throws": n}
        row.update({f"{c} [%]": 100.0 * float((cat == c).mean()) for c in CATEGORIES})
        row.update(
            {
                f"{SUCCESS} of applicable [%]": 100.0 * k / n_app if n_app else math.nan,
                f"95% CI {SUCCESS} [%]": f"{100 * lo:.1f}-{100 * hi:.1f}" if n_app else "-",
                "median recovery [s]": rec["time_to_recover"].median(),
                "p90 recovery [s]": rec["time_to_recover"].quantile(0.9),
                "median altitude lost [m]": rec["altitude_lost"].median(),
                "median crash impact [m/s]": g.loc[g["crashed"], "impact_speed"].median(),
            }
        )
        rows.append(row)
    return pd.DataFrame(rows)


def _edges(x: pd.Series, bins: int) -> np.ndarray:
    lo, hi = float(x.min()), float(x.max())
    if hi <= lo:
        hi = lo + 1e-9
    return np.linspace(lo, hi, bins + 1)


def envelope_figure(table: pd.DataFrame, bins: int = 8):  # type: ignore[no-untyped-def]
    """Share of "recovered and flew on" per (spin, release height) cell, a panel per contender."""
    import matplotlib.pyplot as plt

    table = _with_categories(table)
    ok = table["outcome"] == SUCCESS
    labels = list(dict.fromkeys(table["contender"]))
    fig, axes = plt.subplots(
        1, len(labels), figsize=(5.2 * len(labels) + 1, 4.4), squeeze=False, layout="constrained"
    )
    xe = _edges(table["spin_norm"], bins)
    ye = _edges(table["release_height"], bins)
    im = None
    for ax, label in zip(axes[0], labels, strict=True):
        g = table[table["contender"] == label]
        total, _, _ = np.histogram2d(g["spin_norm"], g["release_height"], bins=(xe, ye))
        good, _, _ = np.histogram2d(
            g.loc[ok[g.index], "spin_norm"], g.loc[ok[g.index], "release_height"], bins=(xe, ye)
        )
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = np.where(total > 0, good / total, np.nan)
        im = ax.pcolormesh(xe, ye, 100 * rate.T, cmap="RdYlGn", vmin=0, vmax=100, shading="flat")
        if bins <= 10:
            for i in range(bins):
                for j in range(bins):
                    if total[i, j] > 0:
                        ax.text(
                            (xe[i] + xe[i + 1]) / 2, (ye[j] + ye[j + 1]) / 2,
                            f"{100 * rate[i, j]:.0f}\nn={int(total[i, j])}",
                            ha="center", va="center", fontsize=7,
                        )  # fmt: skip
        flies = g["outcome"] != NOT_APPLICABLE
        share = 100 * ok[g.index][flies].mean() if flies.any() else math.nan
        ax.set_title(f"{label}: {share:.1f} % {SUCCESS} (of {int(flies.sum())} applicable)")
        ax.set_xlabel("spin magnitude at release [rad/s]")
        ax.set_ylabel("release height [m]")
    assert im is not None
    fig.colorbar(im, ax=axes[0].tolist(), label=f"{SUCCESS} [%]")
    return fig


def distribution_figure(table: pd.DataFrame, column: str, xlabel: str):  # type: ignore[no-untyped-def]
    """Histograms of ``column`` over the throws that recovered, overlaid per contender."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    rec = table[categories(table).isin([RECOVERED, RECOVERED_CRASHED])]
    values = rec[column].dropna()
    if len(values) == 0:
        ax.text(0.5, 0.5, "no recovered throws", ha="center", va="center", transform=ax.transAxes)
    else:
        edges = np.histogram_bin_edges(values, bins=30)
        for label, g in rec.groupby("contender", sort=False):
            ax.hist(
                g[column].dropna(),
                bins=list(edges),
                histtype="step",
                linewidth=1.6,
                label=str(label),
            )
        ax.legend(title="contender")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("throws")
    return fig


def outcome_figure(table: pd.DataFrame):  # type: ignore[no-untyped-def]
    """Stacked shares of every outcome category per contender (each bar is 100 %)."""
    import matplotlib.pyplot as plt

    table = _with_categories(table)
    labels = list(dict.fromkeys(table["contender"]))
    fig, ax = plt.subplots(figsize=(8, 1.4 + 0.5 * len(labels)), layout="constrained")
    left = np.zeros(len(labels))
    for name in CATEGORIES:
        frac = np.array(
            [100 * (table.loc[table["contender"] == lb, "outcome"] == name).mean() for lb in labels]
        )
        ax.barh(labels, frac, left=left, color=COLOURS[name], label=name)
        for y, (x0, w) in enumerate(zip(left, frac, strict=True)):
            if w >= 6:
                ax.text(x0 + w / 2, y, f"{w:.0f}", ha="center", va="center", fontsize=8)
        left += frac
    ax.set_xlim(0, 100)
    ax.set_xlabel("throws [%]")
    ax.invert_yaxis()
    fig.legend(ncols=3, loc="outside lower center", frameon=False, fontsize=8)
    return fig


CAPTIONS = {
    "envelope": f"Recovery envelope: the share of throws in the category '{SUCCESS}' in each cell "
    "of spin magnitude at release and release height, with the cell's throw count.",
    "outcomes": "Every throw in exactly one outcome category (the definitions above); each bar "
    "adds up to 100 %.",
    "recovery_time": "Time from the release to gamma_R >= 0.5, over the throws that recovered "
    f"('{RECOVERED}' and '{RECOVERED_CRASHED}').",
    "altitude_lost": "Release height minus the lowest true height before the recovery, over the "
    "throws that recovered.",
    "esc": f"Share of '{SUCCESS}' per contender against the ESC start-up the throw was flown "
    "with (every contender of a throw flies the same drawn hardware); whiskers: 95 % Wilson "
    "intervals; dashed: the share of throws the physical bound calls recoverable, per class.",
    "regimes": f"Share of '{SUCCESS}' per contender against the release attitude (tilt of the body "
    "z axis from up: upright < 60 deg < sideways < 120 deg < inverted), the GPS setting, the "
    "release speed and the spin magnitude at release; whiskers: 95 % Wilson intervals; n: "
    "throws per group (every contender flies the same throws).",
}
"""Caption of each sweep figure."""

DEFINITIONS = (
    ("not applicable", "the strategy cannot fly the throw at all (ArduPilot's Throw mode "
     "cannot be armed without a position, ModeThrow::requires_GPS()); left "
     "out of that contender's success shares: neither a success nor a failure"),
    ("diverged", "the simulation stopped: NaN state, body rate past the gyro's range, or a "
     "fly-away (counted next, whatever else happened)"),
    ("no launch detected", "gamma_mu never reached 0.5: the motors never started"),
    ("recovered, then crashed", "gamma_R reached 0.5 after the release, then the vehicle hit "
     "the ground faster than the crash speed or too tilted"),
    ("recovered and flew on", "gamma_R reached 0.5 after the release and no crash followed"),
    ("crashed before recovery", "hit the ground too fast or too tilted before gamma_R reached "
     "0.5"),
    ("not recovered, no crash", "none of the above by the end of the run (still falling or "
     "tumbling, or a soft touchdown without a handover)"),
)  # fmt: skip
"""The categories in the order :func:`sim.outcome.classify` tests them."""


def write_report(
    table: pd.DataFrame,
    out: Path,
    title: str = "flightlog sweep",
    sweep_file: str | Path | None = None,
) -> Path:
    """Write figures and ``index.html`` into directory ``out`` (created); returns the HTML path.

    ``sweep_file`` is named in the replay commands of a shoot-out's throw list.
    """
    import matplotlib.pyplot as plt

    from flightlog.sweep import hardware, shootout

    out.mkdir(parents=True, exist_ok=True)
    shoot = has_shootout(table)
    figures = {
        "envelope": envelope_figure(table),
        "outcomes": outcome_figure(table),
        "recovery_time": distribution_figure(
            table, "time_to_recover", "time from release to recovery [s]"
        ),
        "altitude_lost": distribution_figure(table, "altitude_lost", "altitude lost [m]"),
    }
    if shoot:
        figures["regimes"] = shootout.regime_figure(table)
    if hardware.has_esc(table):
        figures["esc"] = hardware.esc_figure(table)
    blocks = []
    for name, fig in figures.items():
        fig.savefig(out / f"{name}.svg")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        (out / f"{name}.png").write_bytes(buf.getvalue())
        plt.close(fig)
        b64 = base64.b64encode(buf.getvalue()).decode()
        img = f'<img alt="{name}" src="data:image/png;base64,{b64}">'
        blocks.append(
            f"<figure>{img}<figcaption>{html.escape(CAPTIONS[name])}</figcaption></figure>"
        )
    summary = summary_table(table)
    n_throws, n_cont = table["throw"].nunique(), table["contender"].nunique()
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}
img{{max-width:100%}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>{len(table)} simulated throws ({n_throws} drawn throws x {n_cont} contenders).</p>
<h2>Outcome categories</h2><p>Every throw is in exactly one, the first that applies:</p>
<ol>{"".join(f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in DEFINITIONS)}</ol>
<h2>Side by side</h2>{summary.to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="-")}
{_shootout_html(table, sweep_file) if shoot else ""}
{hardware.bound_html(table) if hardware.has_bound(table) else ""}
<h2>Figures</h2>{"".join(blocks)}
</body></html>"""
    path = out / "index.html"
    path.write_text(doc)
    if shoot:
        shootout.regime_table(table).to_csv(out / "who_wins.csv", index=False)
        shootout.rescues(table).to_csv(out / "rescues.csv", index=False)
    if hardware.has_esc(table):
        hardware.esc_table(table).to_csv(out / "esc.csv", index=False)
    if hardware.has_bound(table):
        hardware.bound_table(table).to_csv(out / "bound.csv", index=False)
    return path


def has_shootout(table: pd.DataFrame) -> bool:
    """Whether ``table`` compares several contenders with the regime columns of a shoot-out."""
    from flightlog.sweep.shootout import has_regimes

    return has_regimes(table) and table["contender"].nunique() > 1


RESCUES_SHOWN = 50
"""Rows of the rescued-throws list on the page (all of them go to ``rescues.csv``)."""


def _shootout_html(table: pd.DataFrame, sweep_file: str | Path | None) -> str:
    from flightlog.sweep import shootout

    wins = shootout.regime_table(table)
    res = shootout.rescues(table)
    parts = [
        "<h2>Who wins where</h2><p>Share of throws '" + html.escape(SUCCESS) + "' with its 95 % "
        "Wilson interval and the group's throw count (of the throws the contender can fly: "
        "'not applicable' ones are neither successes nor failures); <i>wins</i> names the "
        "best, alone only when its interval clears every other contender's, within each cell "
        "(a label 'X @ CELL').</p>",
        wins.to_html(index=False, na_rep="-"),
        "<h3>Headline: success [%] per GPS setting and release attitude</h3>",
        shootout.headline(table).to_html(na_rep="-"),
        f"<p>{html.escape(shootout.WHY)}</p>",
        "<h3>Where the contenders still depart from their firmware</h3><ul>",
        "".join(f"<li>{html.escape(d)}</li>" for d in shootout.DEPARTURES),
        "</ul>",
    ]
    if not res.empty:
        n_throws = table["throw"].nunique()
        cmd = shootout.replay_command(sweep_file, int(res["throw"].iloc[0]))
        parts += [
            f"<h2>Throws the paper's controller loses</h2><p>{len(res)} of {n_throws} throws "
            "fail with every paper-controller entry and succeed with a throw-mode contender. "
            f"Replay one (every contender, figure report):</p><pre>{html.escape(cmd)}</pre>",
            res.head(RESCUES_SHOWN).to_html(index=False, float_format=lambda v: f"{v:.3g}"),
        ]
        if len(res) > RESCUES_SHOWN:
            parts.append(f"<p>First {RESCUES_SHOWN} shown; all in rescues.csv.</p>")
    return "".join(parts)
