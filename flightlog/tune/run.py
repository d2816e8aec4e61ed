"""``flightlog tune`` end to end: the study, the validation, the files, the report.

Output directory layout::

    OUT/tune.json          what the study is (its key, for --resume) and the validation's
    OUT/study.journal      the Optuna study (journal storage; --resume continues it)
    OUT/tuned.toml         the tuned controller, its provenance in comments at the top
    OUT/baseline.toml      the controller the search started from (Table I by default)
    OUT/tuning.toml        the tuning throws as a plain sweep file, both controllers
    OUT/validation.toml    the validation throws, the same way (``sweep --replay`` them)
    OUT/validation.parquet one row per (validation throw, controller)
    OUT/trials.csv         one row per completed trial
    OUT/report/index.html  figures and tables; OUT/report/interactive.html
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from flightlog.fileio import atomic_path
from flightlog.sweep.spec import SweepSpec
from flightlog.tune.objective import Metrics, metrics
from flightlog.tune.output import TUNED_LABEL, provenance, write_params, write_sweeps
from flightlog.tune.spec import TuneSpec, load_tune
from flightlog.tune.study import META, StudyResult, balanced, flyer, run_study
from flightlog.tune.validate import Paired, losses, paired

SAMPLER = "Optuna TPE (multivariate)"


@dataclass
class TuneResult:
    """Everything the report and the command line show."""

    tune_file: Path
    out: Path
    tune: TuneSpec
    study: StudyResult
    validation: pd.DataFrame
    paired: Paired
    lost: pd.DataFrame
    seconds: float
    validation_seeds: tuple[int, int]

    @property
    def label(self) -> str:
        """The starting controller's label (``Table I``)."""
        return self.study.label


def _changes(tune: TuneSpec, res: StudyResult) -> list[str]:
    out = []
    for p in tune.params:
        a, b = p.value_of(res.base), p.value_of(res.tuned)
        if a != b:
            a_text = "-" if a is None else f"{a:.4g}"
            out.append(f"{p.name} {a_text} -> {b:.4g}" if b is not None else p.name)
    return out


def _share_text(k: int, n: int, lo: float, hi: float) -> str:
    return f"{100 * k / n:.1f} % [{100 * lo:.1f}-{100 * hi:.1f}] ({k}/{n})"


def _say_estimate(sweep: SweepSpec, tune: TuneSpec, slots: int) -> None:
    """One line on stderr when the study will take more than a minute (at SIM_RATE)."""
    from flightlog.sweep.feasible import SIM_RATE

    vehicle_s = (tune.trials + 1) * sweep.throws * sweep.duration
    vehicle_s += 2 * tune.validation_throws * sweep.duration
    seconds = vehicle_s / (SIM_RATE * slots)
    if seconds > 60:
        print(f"tune: about {seconds / 60:.0f} min on {slots} worker(s) at {SIM_RATE:g} "
              "simulated s/s each (rough)", file=sys.stderr)  # fmt: skip


def run_tune(
    tune_file: Path,
    out: Path,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    force: bool = False,
    show_progress: bool = True,
) -> TuneResult:
    """Load, search, validate and write every output but the report."""
    from flightlog.sweep.tally import wilson

    t0 = time.perf_counter()
    sweep, tune = load_tune(tune_file)
    with flyer(scheduler, workers) as (fly, slots):
        if show_progress:
            _say_estimate(sweep, tune, slots)
        res = run_study(sweep, tune, out, fly, slots, resume, force, show_progress)
        write_params(out / "baseline.toml", res.base, [f"flightlog tune: {res.label}, the "
                     "controller the search started from"])  # fmt: skip
        write_params(out / "tuned.toml", res.tuned, ["flightlog tune: provisional (validating)"])
        _, vspec = write_sweeps(out, tune_file, sweep, tune, res.label)
        meta = json.loads((out / META).read_text())
        key = json.dumps([vspec.digest(), res.tuned.digest(), res.base.digest()])
        cached = out / "validation.parquet"
        if meta.get("validated") == key and cached.is_file():
            table = pd.read_parquet(cached)
        else:
            table = fly(balanced(vspec, slots))
            with atomic_path(cached) as tmp:
                table.to_parquet(tmp, index=False)
            meta["validated"] = key
            with atomic_path(out / META) as tmp:
                tmp.write_text(json.dumps(meta, indent=1))
    pair = paired(table, TUNED_LABEL, res.label)
    kt, _, lt, ht = pair.share("tuned")
    kb, _, lb, hb = pair.share("base")
    tb, bb = res.best, res.baseline
    tuning_line = (f"{TUNED_LABEL} {_share_text(tb.recovered, tb.n, *wilson(tb.recovered, tb.n))}"
                   f" vs {res.label} {_share_text(bb.recovered, bb.n, *wilson(bb.recovered, bb.n))}"
                   " recovered and flew on")  # fmt: skip
    shares = (f"{TUNED_LABEL} {_share_text(kt, pair.n, lt, ht)} vs {res.label} "
              f"{_share_text(kb, pair.n, lb, hb)} recovered and flew on")  # fmt: skip
    lines = [shares, pair.verdict()]
    header = provenance(
        study=str(out / "study.journal"), trial=res.best_number, trials=tune.trials,
        tune_file=tune_file, objective=tune.objective,
        constraints=[c.text for c in tune.constraints], seed=tune.seed, tuning=sweep,
        validation=vspec, changes=_changes(tune, res), tuning_line=tuning_line,
        validation_lines=lines, sampler=SAMPLER,
    )  # fmt: skip
    write_params(out / "tuned.toml", res.tuned, header)
    with atomic_path(out / "trials.csv") as tmp:
        res.trials.to_csv(tmp, index=False)
    return TuneResult(tune_file, out, tune, res, table, pair, losses(table, TUNED_LABEL, res.label),
                      time.perf_counter() - t0, (sweep.seed, vspec.seed))  # fmt: skip


def validation_metrics(result: TuneResult) -> dict[str, Metrics]:
    """Each controller's :class:`Metrics` on the validation throws."""
    v = result.validation
    return {str(c): metrics(g) for c, g in v.groupby("contender", sort=False)}
