"""The tune report: ``OUT/report/index.html`` (figures and tables) and ``interactive.html``.

In the sweep report's style (:mod:`flightlog.sweep.report`: one self-contained page,
figures as inline PNG and saved beside it as PNG and SVG, success meaning
"recovered and flew on", Wilson intervals):

* ``convergence``: each trial's share on the tuning throws, the best feasible share
  so far, the starting controller's share;
* ``importance``: which parameters mattered, PED-ANOVA (Watanabe et al. 2023,
  Optuna's ``PedAnovaImportanceEvaluator``: how much the distribution of each
  parameter among the top 10 % of trials differs from its distribution over all);
* ``regimes``: the validation throws' success per release attitude, spin, speed
  (and the ESC start-up, when the sweep draws one), both controllers, Wilson whiskers;
* ``envelope``: the sweep report's recovery envelope (spin against release height) of the
  validation throws, a panel per controller;
* ``slices``: each parameter against the share, every trial;
* tables: the verdict, the validation (Wilson per controller, the paired margin with
  its Newcombe interval), the tuning throws, the parameters, and the validation throws
  the tuned set loses that the starting one recovers, each with its replay command.
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flightlog.sweep.report import CAPTIONS as SWEEP_CAPTIONS
from flightlog.sweep.report import envelope_figure
from flightlog.sweep.tally import wilson
from flightlog.tune.interactive import write_interactive
from flightlog.tune.objective import Metrics
from flightlog.tune.output import LOSSES_SHOWN, TUNED_LABEL, replay_command
from flightlog.tune.run import TuneResult, validation_metrics

CAPTIONS = {
    "convergence": "Share 'recovered and flew on' of every trial on the tuning throws (hollow: "
    "breaks a constraint), the best feasible share so far, and the starting controller's share "
    "on the same throws.",
    "importance": "Which parameters mattered: PED-ANOVA importance (how differently each "
    "parameter is distributed among the best 10 % of trials than among all), normalised to 1; "
    "from a few dozen trials a rough ranking, not a measurement.",
    "regimes": "Validation throws: share 'recovered and flew on' per release attitude (tilt "
    "of the body z axis from up), spin and speed at release (and ESC start-up when drawn), "
    "for both controllers on the same throws; whiskers: 95 % Wilson intervals.",
    "envelope": "Validation throws: "
    + SWEEP_CAPTIONS["envelope"][0].lower()
    + SWEEP_CAPTIONS["envelope"][1:]
    + " One panel per controller (the sweep report's figure).",
    "slices": "Each searched parameter against the trial's share on the tuning throws "
    "(colour: trial number; the star is the best trial).",
}


def esc_column(table: pd.DataFrame) -> str | None:
    """The drawn ESC start-up column of a sweep table, when it has one."""
    cols = [c for c in table.columns if "esc_startup" in c]
    return cols[0] if cols else None


def _bands(x: pd.Series, edges: tuple[float, ...], unit: str) -> tuple[pd.Series, list[str]]:
    labels = [f"< {edges[0]:g} {unit}"]
    labels += [f"{a:g}-{b:g} {unit}" for a, b in itertools.pairwise(edges)]
    labels.append(f">= {edges[-1]:g} {unit}")
    idx = np.searchsorted(np.asarray(edges), np.asarray(x, dtype=float), side="right")
    return pd.Series(np.asarray(labels, dtype=object)[idx], index=x.index), labels


def regimes(table: pd.DataFrame) -> list[tuple[str, pd.Series, list[str]]]:
    """(title, label of each row, order) per regime of the report."""
    from flightlog.sweep.chunk import ATTITUDE_CLASSES

    out = [("release attitude", table["attitude_class"].astype(str), list(ATTITUDE_CLASSES))]
    out.append(("spin at release", *_bands(table["spin_norm"], (4.0, 8.0), "rad/s")))
    out.append(("release speed", *_bands(table["release_speed"], (4.0, 6.0), "m/s")))
    esc = esc_column(table)
    if esc is not None:
        out.append(("ESC start-up", *_bands(table[esc], (0.2, 0.5), "s")))
    return out


def regime_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per regime value and controller: ``k``, ``n``, share and its Wilson interval."""
    from flightlog.sweep.shootout import success_by

    frames = []
    for title, labels, order in regimes(table):
        cells = success_by(table, labels)
        cells["order"] = cells["regime"].map({v: i for i, v in enumerate(order)})
        frames.append(cells.assign(group=title).sort_values(["order", "contender"]))
    return pd.concat(frames, ignore_index=True).drop(columns="order")


def regime_figure(table: pd.DataFrame):  # type: ignore[no-untyped-def]
    """Success per regime value, both controllers, 95 % Wilson whiskers."""
    import matplotlib.pyplot as plt

    groups = regimes(table)
    contenders = list(dict.fromkeys(table["contender"]))
    cells_all = regime_table(table)
    fig, axes = plt.subplots(1, len(groups), figsize=(4.3 * len(groups), 4.0),
                             layout="constrained", sharey=True)  # fmt: skip
    width = 0.8 / len(contenders)
    for ax, (title, _, order) in zip(np.atleast_1d(axes), groups, strict=True):
        cells = cells_all[cells_all["group"] == title]
        values = [v for v in order if (cells["regime"] == v).any()]
        for j, label in enumerate(contenders):
            c = cells[cells["contender"] == label].set_index("regime").reindex(values)
            x = np.arange(len(values)) + (j - (len(contenders) - 1) / 2) * width
            rate = 100 * c["rate"].to_numpy(dtype=float)
            err = np.vstack([rate - 100 * c["lo"].to_numpy(dtype=float),
                             100 * c["hi"].to_numpy(dtype=float) - rate])  # fmt: skip
            ax.bar(x, rate, width, label=label, color=f"C{j}")
            ax.errorbar(x, rate, yerr=err, fmt="none", ecolor="black", elinewidth=0.8, capsize=2)
        ns = [int(cells.loc[cells["regime"] == v, "n"].max()) for v in values]
        ax.set_xticks(np.arange(len(values)), [f"{v}\nn={n}" for v, n in zip(values, ns,
                                                                           strict=True)],
                      fontsize=8)  # fmt: skip
        ax.set_title(title)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("recovered and flew on [%]")
    fig.legend(*np.atleast_1d(axes)[0].get_legend_handles_labels(), ncols=len(contenders),
               loc="outside lower center", frameon=False)  # fmt: skip
    return fig


def convergence_figure(trials: pd.DataFrame, base: Metrics, label: str):  # type: ignore[no-untyped-def]
    """Trial shares, best feasible so far, the starting controller's share."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    ok = trials["feasible"].to_numpy(dtype=bool)
    x, y = trials["trial"].to_numpy(), 100 * trials["share"].to_numpy(dtype=float)
    ax.scatter(x[ok], y[ok], s=18, color="C0", label="trial")
    ax.scatter(x[~ok], y[~ok], s=18, facecolors="none", edgecolors="C3",
               label="trial breaking a constraint")  # fmt: skip
    best = 100 * trials["best_so_far"].to_numpy(dtype=float)
    ax.step(x, np.where(np.isfinite(best), best, np.nan), where="post", color="C2",
            label="best feasible so far")  # fmt: skip
    ax.axhline(100 * base.share, color="0.4", ls="--", lw=1, label=f"{label}")
    ax.set_xlabel("trial")
    ax.set_ylabel("recovered and flew on, tuning throws [%]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig


def importances(study: Any) -> dict[str, float]:
    """PED-ANOVA importance of each parameter ({} when the study is too small to say)."""
    import warnings

    import optuna

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ev = optuna.importance.PedAnovaImportanceEvaluator()
            return dict(optuna.importance.get_param_importances(study, evaluator=ev))
    except (ValueError, RuntimeError, ZeroDivisionError):
        return {}


def importance_figure(imp: dict[str, float]):  # type: ignore[no-untyped-def]
    """Horizontal bars of :func:`importances`."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 0.9 + 0.4 * max(len(imp), 1)), layout="constrained")
    if not imp:
        ax.text(0.5, 0.5, "too few trials to rank the parameters", ha="center", va="center",
                transform=ax.transAxes)  # fmt: skip
        ax.set_axis_off()
        return fig
    names = list(imp)[::-1]
    ax.barh(names, [imp[n] for n in names], color="C0")
    ax.set_xlabel("importance (PED-ANOVA, normalised)")
    ax.set_xlim(0, 1)
    return fig


def slice_figure(  # type: ignore[no-untyped-def]
    trials: pd.DataFrame, names: list[str], logs: dict[str, bool], best: int | None
):
    """Each parameter against the trial's share."""
    import matplotlib.pyplot as plt

    n = len(names)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False,
                             layout="constrained", sharey=True)  # fmt: skip
    y = 100 * trials["share"].to_numpy(dtype=float)
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.set_axis_off()
            continue
        name = names[k]
        ax.scatter(trials[name], y, c=trials["trial"], cmap="viridis", s=16)
        if best is not None:
            b = trials[trials["trial"] == best]
            ax.scatter(b[name], 100 * b["share"], marker="*", s=160, color="C3")
        if logs.get(name):
            ax.set_xscale("log")
        ax.set_xlabel(name)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("recovered and flew on [%]")
    return fig


def _fmt(v: float, digits: int = 2) -> str:
    return "-" if not math.isfinite(v) else f"{v:.{digits}f}"


def _share_cell(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.1f} % [{100 * lo:.1f}-{100 * hi:.1f}]"


def metrics_table(ms: dict[str, Metrics]) -> pd.DataFrame:
    """One row per controller: shares with 95 % Wilson intervals, medians."""
    rows = []
    for label, m in ms.items():
        rows.append({
            "controller": label, "throws": m.n,
            "recovered and flew on [95% CI]": _share_cell(m.recovered, m.n),
            "crashed [95% CI]": _share_cell(m.crashes, m.n),
            "median recovery [s]": _fmt(m.median_recovery_time),
            "median altitude lost [m]": _fmt(m.median_altitude_lost),
        })  # fmt: skip
    return pd.DataFrame(rows)


def params_table(result: TuneResult) -> pd.DataFrame:
    """Each searched parameter: its range, the starting and the tuned value."""
    res = result.study
    rows = []
    for p in result.tune.params:
        a, b = p.value_of(res.base), p.value_of(res.tuned)
        rows.append({"parameter": p.name, "range": f"{p.low:g} to {p.high:g}",
                     "log-uniform": "yes" if p.log else "no",
                     result.label: "-" if a is None else f"{a:.4g}",
                     TUNED_LABEL: "-" if b is None else f"{b:.4g}"})  # fmt: skip
    return pd.DataFrame(rows)


def verdict(result: TuneResult) -> str:
    """The report's first sentence."""
    res = result.study
    if res.best_number is None:
        cons = ", ".join(c.text for c in result.tune.constraints)
        return f"No trial met the constraints ({cons}): tuned.toml is {result.label}."
    if res.tuned == res.base:
        return (f"The search found nothing better than {result.label} on the tuning throws: "
                f"tuned.toml is {result.label}.")  # fmt: skip
    return result.paired.verdict()


def _losses_text(n_lost: int, n: int, label: str) -> str:
    if n_lost == 0:
        return (f"None: {TUNED_LABEL} recovers every one of the {n} validation throws that "
                f"{html.escape(label)} recovers.")  # fmt: skip
    return (f"{n_lost} of {n} validation throws (all in losses.csv). Each command flies the "
            "throw with both controllers and writes their figure reports.")  # fmt: skip


def _figure_block(name: str, fig: Any, out: Path) -> str:
    import matplotlib.pyplot as plt

    fig.savefig(out / f"{name}.svg")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    (out / f"{name}.png").write_bytes(buf.getvalue())
    plt.close(fig)
    b64 = base64.b64encode(buf.getvalue()).decode()
    return (f'<figure><img alt="{name}" src="data:image/png;base64,{b64}"><figcaption>'
            f"{html.escape(CAPTIONS[name])}</figcaption></figure>")  # fmt: skip


def write_report(result: TuneResult, out: Path) -> Path:
    """Figures, ``index.html`` and ``interactive.html`` into ``out``; the index's path."""
    out.mkdir(parents=True, exist_ok=True)
    res, tune = result.study, result.tune
    imp = importances(res.study)
    names = [p.name for p in tune.params]
    figures = {
        "convergence": convergence_figure(res.trials, res.baseline, result.label),
        "regimes": regime_figure(result.validation),
        "envelope": envelope_figure(result.validation),
        "importance": importance_figure(imp),
        "slices": slice_figure(
            res.trials, names, {p.name: p.log for p in tune.params}, res.best_number
        ),
    }
    blocks = "".join(_figure_block(k, f, out) for k, f in figures.items())
    val = metrics_table(validation_metrics(result))
    pair = result.paired
    lo, hi = pair.interval
    margin = pd.DataFrame([{
        "paired on the same throws": f"{TUNED_LABEL} - {result.label}",
        "margin [points]": f"{100 * pair.margin:+.1f}",
        "95% CI (Newcombe paired)": f"{100 * lo:+.1f} to {100 * hi:+.1f}",
        f"only {TUNED_LABEL} recovers": pair.only_tuned,
        f"only {result.label} recovers": pair.only_base,
        "both": pair.both, "neither": pair.neither,
    }])  # fmt: skip
    tuning = metrics_table({result.label: res.baseline, TUNED_LABEL: res.best})
    lost = result.lost
    lost.to_csv(out / "losses.csv", index=False)
    shown = lost.head(LOSSES_SHOWN).copy()
    shown["replay"] = [replay_command(result.out, int(t)) for t in shown["throw"]]
    regime = regime_table(result.validation)
    regime.to_csv(out / "regimes.csv", index=False)

    def tab(df: pd.DataFrame) -> str:
        return df.to_html(index=False, float_format=lambda v: f"{v:.3g}", na_rep="-")

    seeds = result.validation_seeds
    doc = f"""<!doctype html><html><head><meta charset="utf-8"><title>flightlog tune</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}}
table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}
img{{max-width:100%}}p.verdict{{font-size:1.1em;font-weight:bold}}code{{font-size:.9em}}</style>
</head><body>
<h1>flightlog tune {html.escape(result.tune_file.name)}</h1>
<p class="verdict">{html.escape(verdict(result))}</p>
<p>{len(res.trials)} trials ({html.escape("Optuna TPE, seed " + str(tune.seed))}) on
{res.baseline.n} tuning throws (sweep seed {seeds[0]}); validated on {pair.n} throws drawn
with sweep seed {seeds[1]}, which the search never saw. Objective: the share 'recovered and
flew on' (ties: lower median recovery time, then less altitude lost)
{
        html.escape("; constraints: " + ", ".join(c.text for c in tune.constraints))
        if tune.constraints
        else ""
    }. <a href="interactive.html">Interactive page</a>.</p>
<h2>Validation (throws the search never saw)</h2>{tab(val)}{tab(margin)}
<h2>Tuning throws (where the search looked)</h2>{tab(tuning)}
<p>The tuning share of the best trial is biased upwards (it is the best of
{len(res.trials)}); the validation share is not.</p>
<h2>Parameters</h2>{tab(params_table(result))}
<p>tuned.toml holds the tuned controller (replay, simulate, compare and sweep take it as it is).</p>
<h2>Throws {TUNED_LABEL} loses that {html.escape(result.label)} recovers</h2>
<p>{_losses_text(len(lost), pair.n, result.label)}</p>{tab(shown) if len(shown) else ""}
<h2>Figures</h2>{blocks}
</body></html>"""
    path = out / "index.html"
    path.write_text(doc)
    write_interactive(result, out, imp)
    return path
