"""The hardware columns of a sweep's table in its report: success against the ESC start-up, and
each contender against the physical bound (issue 20).

``esc_startup`` is the ESCs' start-up a throw was flown with (drawn per throw by ``[airframe]
esc_startup``, or the contender's own airframe's); ``recoverable`` is
:func:`plant.bound.recoverable` for the contender's class (``bound_class``: the motors
stopped until a launch is detected, or idling from the hand), from physics alone.  Tables
written before these columns existed get neither the figure nor the table.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from flightlog.sweep.tally import SUCCESS, categories, wilson
from sim.outcome import NOT_APPLICABLE

ESC_BINS = 6
"""Bins of the ESC start-up axis (equal width over the drawn range)."""


def has_esc(table: pd.DataFrame) -> bool:
    """Whether ``table`` carries a varying ESC start-up (a figure is worth drawing)."""
    return "esc_startup" in table and table["esc_startup"].nunique() > 1


def has_bound(table: pd.DataFrame) -> bool:
    """Whether ``table`` carries the physical bound."""
    return "recoverable" in table


def _success(table: pd.DataFrame) -> pd.Series:
    return categories(table) == SUCCESS


def esc_table(table: pd.DataFrame, bins: int = ESC_BINS) -> pd.DataFrame:
    """Success share per contender and ESC start-up, with 95 % Wilson intervals.

    The start-ups are binned (``bins`` of equal width) when drawn, or taken one by one when
    the table holds no more than ``bins`` values (the shoot-out's cells: 0.15 s and 1.0 s).
    Success counts the throws a contender can fly ("not applicable" ones, ArduPilot without
    a position, are left out, as in every other table of the report)."""
    esc = table["esc_startup"].to_numpy(dtype=float)
    values = np.unique(esc)
    if len(values) <= bins:
        idx = np.searchsorted(values, esc)
        names = [f"{v:.2f}" for v in values]
        mids = list(values)
    else:
        lo, hi = float(values[0]), float(values[-1])
        edges = np.linspace(lo, hi, bins + 1)
        idx = np.clip(np.searchsorted(edges, esc, side="right") - 1, 0, bins - 1)
        names = [f"{edges[b]:.2f}-{edges[b + 1]:.2f}" for b in range(bins)]
        mids = [0.5 * (edges[b] + edges[b + 1]) for b in range(bins)]
    ok = _success(table)
    flies = categories(table) != NOT_APPLICABLE
    rows = []
    for (label, key), g in table.groupby([table["contender"], idx], sort=False):
        b = int(key)  # type: ignore[call-overload]
        k, n = int(ok[g.index].sum()), int(flies[g.index].sum())
        c_lo, c_hi = wilson(k, n)
        row = {
            "contender": label,
            "ESC start-up [s]": names[b],
            "mid [s]": mids[b],
            "throws": len(g),
            "not applicable": len(g) - n,
            "success [%]": 100.0 * k / n if n else np.nan,
            "ci_lo": 100.0 * c_lo,
            "ci_hi": 100.0 * c_hi,
        }
        if has_bound(table):
            row["recoverable [%]"] = 100.0 * float(g["recoverable"].mean())
        rows.append(row)
    return pd.DataFrame(rows).sort_values(["contender", "mid [s]"], kind="stable")


def _strategy(label: str) -> str:
    """A contender's label without its shoot-out cell (``"default @ esc 1.0 s"``: ``default``),
    so one line joins a strategy's points across the cells."""
    return label.split(" @ ")[0]


def esc_figure(table: pd.DataFrame):  # type: ignore[no-untyped-def]
    """Success against the ESC start-up, one line per strategy (95 % whiskers), and the
    bound's recoverable share per class dashed."""
    import matplotlib.pyplot as plt

    t = esc_table(table).assign(strategy=lambda d: d["contender"].map(_strategy))
    fig, ax = plt.subplots(figsize=(8, 4.4), layout="constrained")
    order = list(dict.fromkeys(t["strategy"]))
    colours = plt.get_cmap("tab10" if len(order) <= 10 else "tab20")
    span = float(t["mid [s]"].max() - t["mid [s]"].min()) or 1.0
    for j, label in enumerate(order):
        g = t[t["strategy"] == label].sort_values("mid [s]")
        yerr = np.clip(
            np.vstack([g["success [%]"] - g["ci_lo"], g["ci_hi"] - g["success [%]"]]), 0.0, None
        )
        x = g["mid [s]"] + (j - (len(order) - 1) / 2) * 0.006 * span  # whiskers side by side
        ax.errorbar(x, g["success [%]"], yerr=yerr, marker="o", ms=4, capsize=3,
                    color=colours(j), label=label)  # fmt: skip
    if has_bound(table):
        for klass, g in table.groupby("bound_class", sort=False):
            first = g["contender"].iloc[0]
            b = t[t["strategy"] == _strategy(first)].sort_values("mid [s]")
            ax.plot(b["mid [s]"], b["recoverable [%]"], ls="--", color="k" if klass == "launch"
                    else "0.5", label=f"physical bound ({klass})")  # fmt: skip
    ax.set_xlabel("ESC start-up [s]")
    ax.set_ylabel(f"{SUCCESS} [%] of the throws it can fly")
    ax.set_ylim(-2, 104)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return fig


def bound_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per contender: its class, the share of throws the bound calls recoverable for that
    class, its success overall and as a share of the recoverable throws, and how many throws
    it won that the bound rules out (a bound that is beaten is wrong: this must be 0)."""
    ok = _success(table)
    rows = []
    for label, g in table.groupby("contender", sort=False):
        rec = g["recoverable"].astype(bool)
        s = ok[g.index]
        rows.append(
            {
                "contender": label,
                "bound class": g["bound_class"].iloc[0] if "bound_class" in g else "",
                "throws": len(g),
                "recoverable [%]": 100.0 * float(rec.mean()),
                "success [%]": 100.0 * float(s.mean()),
                "success / recoverable [%]": 100.0 * float(s[rec].mean()) if rec.any() else np.nan,
                "won where the bound says no": int((s & ~rec).sum()),
            }
        )
    return pd.DataFrame(rows)


def tightness(table: pd.DataFrame) -> dict[str, float]:
    """How tight the bound is, per class: of the throws it calls recoverable, the share that
    some contender of that class recovered (1.0: every throw it allows, something won)."""
    ok = _success(table)
    out: dict[str, float] = {}
    for klass, g in table.groupby("bound_class", sort=False):
        rec = g.groupby("throw")["recoverable"].first()
        won = ok[g.index].groupby(g["throw"]).any()
        out[str(klass)] = float(won[rec].mean()) if rec.any() else float("nan")
    return out


def bound_html(table: pd.DataFrame) -> str:
    """The report's section on the physical bound."""
    import html

    tight = tightness(table)
    words = "; ".join(
        f"{k} class: {100 * v:.0f} % of the throws it calls recoverable were won by some "
        f"contender of the class"
        for k, v in tight.items()
    )
    return (
        "<h2>Against the physical bound</h2><p>Could any controller have avoided the crash? "
        "From physics alone (plant.bound: the airframe's thrust and torque limits, the rotor "
        "lag, the ESC start-up counted from the start of the push for a controller whose "
        "motors wait for a launch, or paid in the hand for one whose motors idle while it "
        "waits, perfect knowledge of the state), with every relaxation optimistic. Its "
        f"tightness: {html.escape(words)}.</p>"
        + bound_table(table).to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="-")
    )
