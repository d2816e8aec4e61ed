"""The shoot-out side by side: success per regime with intervals, who wins where, rescues.

A sweep that compares the paper's controller with throw-mode contenders
(:mod:`sim.contenders`) asks which strategy recovers from which throws.  Every
number here counts the exclusive outcome categories of :func:`sim.outcome.classify`
(success is "recovered and flew on", as in the rest of the report):

* :func:`success_by`: the success share of each contender within each value of a
  regime column, with its 95 % Wilson interval and count;
* :func:`regime_table`: those shares for every regime of :data:`REGIMES`
  (release attitude, GPS, release speed, spin) and who wins each: the contender
  with the highest share, named alone only when its interval clears every other
  contender's (otherwise the ones whose intervals overlap it are named with it);
* :func:`regime_figure`: the same as grouped bars with interval whiskers;
* :func:`rescues`: the throws every paper-controller entry fails and a
  throw-mode contender flies, by index and seed, with the command that replays one.
"""

from __future__ import annotations

import itertools
import math
import shlex
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.sweep.chunk import ATTITUDE_CLASSES
from sim.outcome import NOT_APPLICABLE, RECOVERED

SUCCESS = RECOVERED


def _band(edges: tuple[float, ...], unit: str) -> Callable[[pd.Series], pd.Series]:
    labels = [f"< {edges[0]:g} {unit}"]
    labels += [f"{a:g}-{b:g} {unit}" for a, b in itertools.pairwise(edges)]
    labels += [f">= {edges[-1]:g} {unit}"]

    def cut(x: pd.Series) -> pd.Series:
        idx = np.searchsorted(np.asarray(edges), np.asarray(x, dtype=np.float64), side="right")
        return pd.Series(np.asarray(labels, dtype=object)[idx], index=x.index)

    cut.order = labels  # type: ignore[attr-defined]
    return cut


def _attitude(t: pd.DataFrame) -> pd.Series:
    return t["attitude_class"].astype(str)


def _gps(t: pd.DataFrame) -> pd.Series:
    return pd.Series(np.where(t["gps"].astype(bool), "GPS", "no GPS"), index=t.index)


_SPEED = _band((5.0,), "m/s")
_SPIN = _band((4.0, 8.0), "rad/s")

REGIMES: dict[str, tuple[str, Callable[[pd.DataFrame], pd.Series], list[str]]] = {
    "attitude": ("release attitude", _attitude, list(ATTITUDE_CLASSES)),
    "gps": ("GPS fixes", _gps, ["GPS", "no GPS"]),
    "speed": ("release speed", lambda t: _SPEED(t["release_speed"]), _SPEED.order),  # type: ignore[attr-defined]
    "spin": ("spin at release", lambda t: _SPIN(t["spin_norm"]), _SPIN.order),  # type: ignore[attr-defined]
}
"""Regime name -> (title, labeller of each row, order of its values)."""


def has_regimes(table: pd.DataFrame) -> bool:
    """Whether ``table`` has the columns the regimes need (sweeps since the shoot-out)."""
    return {"attitude_class", "gps", "release_speed", "spin_norm"} <= set(table.columns)


def success_by(table: pd.DataFrame, labels: pd.Series) -> pd.DataFrame:
    """Per (regime value, contender): ``k``, ``n``, ``rate``, ``lo``, ``hi`` (95 % Wilson).

    ``n`` counts the throws the contender can fly: "not applicable" ones (ArduPilot
    without a position) are neither successes nor failures (``n = 0``: no rate).
    """
    from flightlog.sweep.tally import categories, wilson

    cats = categories(table)
    ok = cats == SUCCESS
    flies = cats != NOT_APPLICABLE
    rows = []
    keys = pd.DataFrame({"regime": labels.to_numpy(), "contender": table["contender"].to_numpy()})
    for (value, label), g in keys.groupby(["regime", "contender"], sort=False):
        idx = table.index[g.index]
        k, n = int(ok[idx].sum()), int(flies[idx].sum())
        lo, hi = wilson(k, n)
        rows.append({"regime": value, "contender": label, "k": k, "n": n,
                     "rate": k / n if n else math.nan, "lo": lo, "hi": hi})  # fmt: skip
    return pd.DataFrame(rows)


def _winner(cells: pd.DataFrame) -> str:
    cells = cells[cells["n"] > 0]
    if cells.empty:
        return "-"
    best = cells.iloc[int(np.argmax(cells["rate"].to_numpy(dtype=float)))]
    tied = cells[(cells["contender"] != best["contender"]) & (cells["hi"] >= best["lo"])]
    if tied.empty:
        return str(best["contender"])
    names = [str(best["contender"]), *[str(c) for c in tied["contender"]]]
    return " ~ ".join(names) + " (intervals overlap)"


CELL_MARK = " @ "
"""A label ``"px4-throw @ esc 0.15 s"`` puts a contender in cell ``"esc 0.15 s"``: the shipped
shoot-out flies every strategy under two ESC start-ups, and who wins is decided within a cell."""


def cell_of(label: str) -> str:
    """The cell a contender label names after :data:`CELL_MARK` ("" when none)."""
    return label.split(CELL_MARK, 1)[1] if CELL_MARK in label else ""


def regime_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per regime value: each contender's success ``%`` [95 % CI] (n), and who wins
    (within each cell of :func:`cell_of`, a ``wins`` column per cell)."""
    contenders = list(dict.fromkeys(table["contender"]))
    cells_of = list(dict.fromkeys(cell_of(str(c)) for c in contenders))
    rows = []
    for title, labeller, order in REGIMES.values():
        cells = success_by(table, labeller(table))
        for value in order:
            c = cells[cells["regime"] == value]
            if c.empty:
                continue
            row: dict[str, object] = {"regime": title, "value": value}
            for label in contenders:
                x = c[c["contender"] == label]
                if x.empty:
                    row[label] = "-"
                    continue
                r = x.iloc[0]
                if r["n"] == 0:
                    row[label] = "not applicable"
                    continue
                ci = f"[{100 * r['lo']:.0f}-{100 * r['hi']:.0f}]"
                row[label] = f"{100 * r['rate']:.0f} % {ci} (n={r['n']})"
            for cell in cells_of:
                mine = c[[cell_of(str(n)) == cell for n in c["contender"]]]
                row[f"wins ({cell})" if cell else "wins"] = _winner(mine)
            rows.append(row)
    return pd.DataFrame(rows)


def headline(table: pd.DataFrame) -> pd.DataFrame:
    """Success share [%] of each contender per (GPS, release attitude): the headline table.

    Rows: contender; columns: ``GPS upright`` ... ``no GPS inverted`` and ``all``; each
    share counts the throws the contender can fly ("not applicable" left out, shown as
    "n/a").
    """
    from flightlog.sweep.tally import categories

    cats = categories(table)
    t = table.assign(_ok=cats == SUCCESS, _flies=cats != NOT_APPLICABLE, _gps=_gps(table))
    out: dict[str, dict[str, str]] = {}
    for label in dict.fromkeys(t["contender"]):
        g = t[t["contender"] == label]
        row: dict[str, str] = {}
        for gps in ("GPS", "no GPS"):
            for att in ATTITUDE_CLASSES:
                h = g[(g["_gps"] == gps) & (g["attitude_class"].astype(str) == att)]
                n = int(h["_flies"].sum())
                row[f"{gps} {att}"] = f"{100 * h['_ok'].sum() / n:.1f}" if n else "n/a"
        n = int(g["_flies"].sum())
        row["all"] = f"{100 * g['_ok'].sum() / n:.1f}" if n else "n/a"
        out[str(label)] = row
    return pd.DataFrame(out).T.rename_axis("contender")


def regime_figure(table: pd.DataFrame):  # type: ignore[no-untyped-def]
    """Success share per regime value and contender, with 95 % Wilson whiskers."""
    import matplotlib.pyplot as plt

    contenders = list(dict.fromkeys(table["contender"]))
    fig, axes = plt.subplots(1, len(REGIMES), figsize=(4.2 * len(REGIMES), 4.0),
                             layout="constrained", sharey=True)  # fmt: skip
    width = 0.8 / max(len(contenders), 1)
    colours = plt.get_cmap("tab10" if len(contenders) <= 10 else "tab20")  # no colour twice
    for ax, (title, labeller, order) in zip(axes, REGIMES.values(), strict=True):
        cells = success_by(table, labeller(table))
        values = [v for v in order if (cells["regime"] == v).any()]
        for j, label in enumerate(contenders):
            c = cells[cells["contender"] == label].set_index("regime").reindex(values)
            x = np.arange(len(values)) + (j - (len(contenders) - 1) / 2) * width
            rate = 100 * c["rate"].to_numpy(dtype=float)
            err = np.vstack([rate - 100 * c["lo"].to_numpy(dtype=float),
                             100 * c["hi"].to_numpy(dtype=float) - rate])  # fmt: skip
            ax.bar(x, rate, width, label=label, color=colours(j))
            ax.errorbar(x, rate, yerr=err, fmt="none", ecolor="black", elinewidth=0.8, capsize=2)
        ns = [int(cells.loc[cells["regime"] == v, "n"].max()) for v in values]
        ticks = [f"{v}\nn={n}" for v, n in zip(values, ns, strict=True)]
        ax.set_xticks(np.arange(len(values)), ticks, fontsize=8)
        ax.set_title(title)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel(f"{SUCCESS} [%]")
    fig.legend(*axes[0].get_legend_handles_labels(), ncols=min(len(contenders), 6),
               loc="outside lower center", frameon=False)  # fmt: skip
    return fig


def rescues(table: pd.DataFrame) -> pd.DataFrame:
    """Throws every paper-controller entry fails and at least one throw-mode contender flies.

    Needs the ``strategy`` column (``"paper"`` for the paper's controller); one row
    per throw: index, seed, the paper's outcome, who succeeded, the release.
    """
    from flightlog.sweep.tally import categories

    if "strategy" not in table or not (table["strategy"] != "paper").any():
        return pd.DataFrame()
    t = table.assign(_ok=categories(table) == SUCCESS)
    paper = t[t["strategy"] == "paper"]
    if paper.empty:
        return pd.DataFrame()
    paper_ok = paper.groupby("throw")["_ok"].any()
    paper_outcome = paper.groupby("throw")["outcome"].first()
    others = t[(t["strategy"] != "paper") & t["_ok"]]
    winners = others.groupby("throw")["contender"].apply(lambda s: ", ".join(map(str, s)))
    lost = [i for i in winners.index if not paper_ok.get(i, True)]
    first = t[t["strategy"] == "paper"].drop_duplicates("throw").set_index("throw")
    cols = ["seed", "release_height", "release_speed", "spin_norm", "attitude_class", "gps"]
    out = first.loc[lost, [c for c in cols if c in first]].copy()
    out.insert(0, "paper outcome", paper_outcome.loc[lost])
    out.insert(1, "succeeded", winners.loc[lost])
    out.index.name = "throw"
    return out.reset_index()


DEPARTURES = (
    "ArduPilot (master 2a929aeaf4, sim.contenders.ardupilot): the loop runs at 200 Hz, not "
    "400 Hz (the spool stage's length within 5 ms); the thrust curve MOT_THST_EXPO is taken "
    "as calibrated, so in flight the commanded thrust is the thrust, and a rotor at "
    "MOT_SPIN_MIN gives 1 % of full thrust (the firmware's curve says 0); the height loop's "
    "position part is a P, not AC_PosControl's square-root controller; THROW_ALT_MIN/MAX "
    "and THROW_NEXTMODE are not modelled; the rate loops are tuned for this airframe, not "
    "ArduPilot's defaults.  The '2026' setting models pull request #32475, still open "
    "upstream, from its description (its drop confirmation, spool-up abort and EKF source "
    "switching are not modelled).",
    "PX4 (main 44013e351c, sim.contenders.px4): the altitude is locked where the vehicle "
    "first slows below MPC_HOLD_MAX_Z after the release; the firmware's flight task already "
    "runs while the vehicle is held and may have locked it in the hand.  The stick "
    "trajectory (MPC_POS_MODE 4) is at rest and not modelled, the hover thrust is known, "
    "the horizontal lock uses 0.3 m/s, and the rate loops are ours.  Without GPS it flies "
    "Altitude mode (Position mode needs a position to be armed).",
    "Both: the ESC start-up is the plant's, one value per cell (a params file per entry) "
    "rather than drawn per throw; GPS fixes are white noise at 5 Hz, no latency.",
)
"""Where the contenders still depart from their firmware (stated in the shoot-out report)."""

WHY = (
    "Why the ranking changes with the ESC: the start-up counts from the moment a strategy "
    "enables its motors.  The paper's controller and the default enable them at the launch "
    "(in the push), ArduPilot with the motors stopped (THROW_MOT_START = 0) once it has "
    "confirmed the throw, about 0.25 s after the release, and it then spools for 0.5 s, "
    "PX4 only once the vehicle falls (past the apex, or, for a throw slower than "
    "COM_THROW_SPEED, once it falls that fast); ArduPilot with the motors spinning in the "
    "hand (THROW_MOT_START = 1) has paid the start-up before the throw.  With the "
    "AR.Drone's 1.0 s start-up every strategy that starts from stop falls for a second or "
    "more and PX4, starting last, loses nearly everything; with a 0.15 s ESC the "
    "strategies' own logic decides.  Without GPS ArduPilot's Throw mode cannot be armed "
    "(not applicable, left out of its shares); PX4 flies those throws in Altitude mode and "
    "the paper's controller needs no position."
)
"""The mechanisms behind the shoot-out's ranking (the report's reading of its table)."""


def replay_command(sweep_file: str | Path | None, throw: int) -> str:
    """The command that replays throw ``throw`` of ``sweep_file`` with every contender."""
    f = shlex.quote(str(sweep_file)) if sweep_file is not None else "SWEEP.toml"
    return f"flightlog sweep {f} --replay {throw} --out out/throw-{throw}"
