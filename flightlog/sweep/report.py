"""The recovery-envelope report of a sweep: heat maps, distributions, a side-by-side table.

Figures (PNG and SVG) and a self-contained ``index.html``:

* ``envelope``: success rate against spin magnitude and release height, one
  panel per contender (the recovery envelope), cells annotated with their
  throw counts so thin cells are not over-read;
* ``recovery_time`` and ``altitude_lost``: distributions of the recovered throws;
* ``outcomes``: a stacked bar of recovered / not recovered / crashed / diverged;
* a table per contender: success rate with its 95 % Wilson interval, median and
  90th percentile recovery time, altitude lost, crash rate, impact speed.
"""

from __future__ import annotations

import base64
import html
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

SUCCESS = "recovered"


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n``."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def summary_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per contender: rates and recovery statistics."""
    rows = []
    for label, g in table.groupby("contender", sort=False):
        n = len(g)
        k = int(g[SUCCESS].sum())
        lo, hi = wilson(k, n)
        rec = g[g[SUCCESS]]
        rows.append(
            {
                "contender": label,
                "throws": n,
                "recovered [%]": 100.0 * k / n,
                "95% CI [%]": f"{100 * lo:.1f}-{100 * hi:.1f}",
                "median recovery [s]": rec["time_to_recover"].median(),
                "p90 recovery [s]": rec["time_to_recover"].quantile(0.9),
                "median altitude lost [m]": rec["altitude_lost"].median(),
                "crashed [%]": 100.0 * g["crashed"].mean(),
                "diverged [%]": 100.0 * g["diverged"].mean(),
                "median impact speed [m/s]": g.loc[g["crashed"], "impact_speed"].median(),
            }
        )
    return pd.DataFrame(rows)


def _edges(x: pd.Series, bins: int) -> np.ndarray:
    lo, hi = float(x.min()), float(x.max())
    if hi <= lo:
        hi = lo + 1e-9
    return np.linspace(lo, hi, bins + 1)


def envelope_figure(table: pd.DataFrame, bins: int = 8):  # type: ignore[no-untyped-def]
    """Success rate on a (spin magnitude, release height) grid, one panel per contender."""
    import matplotlib.pyplot as plt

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
            g.loc[g[SUCCESS], "spin_norm"], g.loc[g[SUCCESS], "release_height"], bins=(xe, ye)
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
        ax.set_title(f"{label}: {100 * g[SUCCESS].mean():.1f} % recovered")
        ax.set_xlabel("spin magnitude at release [rad/s]")
        ax.set_ylabel("release height [m]")
    assert im is not None
    fig.colorbar(im, ax=axes[0].tolist(), label="recovered [%]")
    return fig


def distribution_figure(table: pd.DataFrame, column: str, xlabel: str):  # type: ignore[no-untyped-def]
    """Histograms of ``column`` over recovered throws, overlaid per contender."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    rec = table[table[SUCCESS]]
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
    """Stacked outcome fractions per contender."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
    labels = list(dict.fromkeys(table["contender"]))
    cats = {
        "recovered": lambda g: g[SUCCESS] & ~g["crashed"],
        "not recovered": lambda g: ~g[SUCCESS] & ~g["crashed"] & ~g["diverged"],
        "crashed": lambda g: g["crashed"] & ~g["diverged"],
        "diverged": lambda g: g["diverged"],
    }
    colours = {
        "recovered": "#2a9d3f",
        "not recovered": "#e9c46a",
        "crashed": "#d62828",
        "diverged": "#6c757d",
    }
    left = np.zeros(len(labels))
    for name, pick in cats.items():
        frac = np.array([100 * pick(table[table["contender"] == lb]).mean() for lb in labels])
        ax.barh(labels, frac, left=left, color=colours[name], label=name)
        left += frac
    ax.set_xlim(0, 100)
    ax.set_xlabel("throws [%]")
    ax.legend(ncols=4, loc="upper center", bbox_to_anchor=(0.5, -0.35), frameon=False)
    return fig


def write_report(table: pd.DataFrame, out: Path, title: str = "flightlog sweep") -> Path:
    """Write figures and ``index.html`` into directory ``out`` (created); returns the HTML path."""
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    figures = {
        "envelope": envelope_figure(table),
        "outcomes": outcome_figure(table),
        "recovery_time": distribution_figure(
            table, "time_to_recover", "time from release to recovery [s]"
        ),
        "altitude_lost": distribution_figure(table, "altitude_lost", "altitude lost [m]"),
    }
    blocks = []
    for name, fig in figures.items():
        fig.savefig(out / f"{name}.svg")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        (out / f"{name}.png").write_bytes(buf.getvalue())
        plt.close(fig)
        b64 = base64.b64encode(buf.getvalue()).decode()
        img = f'<img alt="{name}" src="data:image/png;base64,{b64}">'
        blocks.append(f"<figure>{img}<figcaption>{name}</figcaption></figure>")
    summary = summary_table(table)
    n_throws, n_cont = table["throw"].nunique(), table["contender"].nunique()
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}
img{{max-width:100%}}</style></head><body>
<h1>{html.escape(title)}</h1>
<p>{len(table)} simulated throws ({n_throws} drawn throws x {n_cont} contenders).</p>
<h2>Side by side</h2>{summary.to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="-")}
<h2>Figures</h2>{"".join(blocks)}
</body></html>"""
    path = out / "index.html"
    path.write_text(doc)
    return path
