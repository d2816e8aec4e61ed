"""The search: an Optuna study whose every trial is a sweep of the same drawn throws.

Why TPE (Optuna's ``TPESampler``, multivariate) and not CMA-ES:

* the objective is a count of recovered throws: a step function of the gains,
  flat in places and noisy from throw to throw.  TPE ranks trials into good and
  bad and models where the good ones are, so it needs no gradient, no scale and
  no smoothness; CMA-ES adapts a covariance from the *values*, and with a budget
  of tens of trials (a few minutes on a laptop) it has one or two generations
  (population 4 + 3 ln d) before the budget is spent;
* "no more crashes than Table I" is a constraint, and TPE takes constraints
  (``constraints_func``, Optuna >= 3.0: infeasible trials count as bad); Optuna's
  CMA-ES takes none;
* log-uniform ranges are native to TPE (it models the log of the value).

Common random numbers: every trial flies the sweep's throws, drawn from
``(seed, index)`` and flown with the same per-throw noise seeds
(:func:`flightlog.sweep.chunk.run_chunk`), so two trials differ only by their
parameters.  The first trial is the starting controller (Table I), when its
values lie inside the ranges, so the best trial is never worse than it on the
tuning throws.

Storage and resume: the study is Optuna's journal file ``OUT/study.journal``
(append-only, no database).  Trials run one after the other (the chunks of one
trial in parallel), and the sampler of trial ``k`` is seeded from ``(seed, k)``
with ``k`` the number of completed trials, so a study depends only on its seed:
an interrupted study resumed with ``--resume`` ends with the same trials as one
that ran straight through (a trial cut short is marked failed and run again).
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import shutil
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller import ControllerParams
from flightlog.errors import OutputError
from flightlog.fileio import MARKER, MARKER_TEXT, atomic_path, flightlog_made
from flightlog.sweep.backend import dask_client
from flightlog.sweep.chunk import run_chunk
from flightlog.sweep.spec import Contender, SweepSpec
from flightlog.tune.objective import Metrics, metrics, rank_key, score, violations
from flightlog.tune.spec import TuneSpec, base_controller, baseline_label

STUDY_NAME = "flightlog-tune"
JOURNAL = "study.journal"
META = "tune.json"

Fly = Callable[[SweepSpec], pd.DataFrame]


def balanced(spec: SweepSpec, slots: int) -> SweepSpec:
    """``spec`` re-chunked into a multiple of ``slots`` chunks, none above ``spec.chunk``
    (results do not depend on the chunking; every worker gets the same share)."""
    rounds = math.ceil(spec.throws / (max(slots, 1) * spec.chunk))
    return dataclasses.replace(spec, chunk=max(1, math.ceil(spec.throws / (slots * rounds))))


@contextlib.contextmanager
def flyer(scheduler: str | None, workers: int | None) -> Iterator[tuple[Fly, int]]:
    """A function flying every chunk of a sweep (one table back) and the worker count.

    ``scheduler="inline"``: in this process, chunk after chunk; else a Dask cluster
    (:func:`flightlog.sweep.backend.dask_client`), one client for the whole study.
    """
    if scheduler == "inline":

        def inline(spec: SweepSpec) -> pd.DataFrame:
            return _sorted([run_chunk(spec, k) for k in range(spec.n_chunks)])

        yield inline, 1
        return
    with dask_client(scheduler, workers) as client:
        slots = int(sum(client.nthreads().values())) or 1

        def remote(spec: SweepSpec) -> pd.DataFrame:
            futures = [
                client.submit(run_chunk, spec, k, pure=False, retries=2)
                for k in range(spec.n_chunks)
            ]
            return _sorted(client.gather(futures))

        yield remote, slots


def _sorted(frames: list[pd.DataFrame]) -> pd.DataFrame:
    table = pd.concat(frames, ignore_index=True)
    return table.sort_values(["throw", "contender"], kind="stable").reset_index(drop=True)


@dataclass
class StudyResult:
    """A finished study: its trials, the starting controller's and the best trial's scores."""

    study: Any
    baseline: Metrics
    label: str
    base: ControllerParams
    tuned: ControllerParams
    best_number: int | None
    best_values: dict[str, float]
    best: Metrics
    trials: pd.DataFrame


def _prepare(out: Path, key: str, resume: bool, force: bool) -> bool:
    """Make ``out`` ready; True when a study is already there to resume."""
    meta = out / META
    if out.exists() and any(out.iterdir()):
        if resume:
            if not meta.is_file():
                raise OutputError(out, f"cannot resume: no {META} (not a tune directory)")
            if json.loads(meta.read_text()).get("study_key") != key:
                raise OutputError(out, "cannot resume: it holds another study (the tune file's "
                                  "throws, controller or [tune] search changed)")  # fmt: skip
            return True
        if not flightlog_made(out):
            raise OutputError(
                out, "holds files flightlog did not write; name a new or empty folder"
            )
        if not force:
            raise OutputError(out, "exists and is not empty (use --resume to continue it, "
                              "--force to replace)")  # fmt: skip
        shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text(MARKER_TEXT)
    with atomic_path(meta) as tmp:
        tmp.write_text(json.dumps({"study_key": key, "created_unix": time.time()}, indent=1))
    return False


def open_study(out: Path, key: str, resume: bool = False, force: bool = False) -> Any:
    """The study stored in ``out`` (created, or loaded with ``resume``)."""
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    existing = _prepare(out, key, resume, force)
    storage = JournalStorage(JournalFileBackend(str(out / JOURNAL)))
    if existing:
        try:
            return optuna.load_study(study_name=STUDY_NAME, storage=storage)
        except KeyError:
            pass  # killed before the study was created: start it
    return optuna.create_study(study_name=STUDY_NAME, storage=storage, direction="maximize")


def _sampler(tune: TuneSpec, completed: int) -> Any:
    import optuna

    seed = int(np.random.SeedSequence([tune.seed, completed]).generate_state(1)[0])
    cons = None
    if tune.constraints:

        def cons(trial: Any) -> list[float]:
            return list(trial.user_attrs.get("constraints", [1e6] * len(tune.constraints)))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning of multivariate/constraints
        return optuna.samplers.TPESampler(
            seed=seed, n_startup_trials=tune.startup, multivariate=True,
            warn_independent_sampling=False, constraints_func=cons,
        )  # fmt: skip


def _fail_stale(study: Any) -> None:
    """Trials a killed run left running are failed (they run again, same seed)."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
        if t.state == TrialState.RUNNING:
            study.tell(t.number, state=TrialState.FAIL)


def completed_trials(study: Any) -> list[Any]:
    """The study's completed trials, in order."""
    from optuna.trial import TrialState

    return list(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def feasible(trial: Any) -> bool:
    """Whether a completed trial met every constraint."""
    return all(v <= 0 for v in trial.user_attrs.get("constraints", []))


def best_trial(study: Any) -> Any | None:
    """The best feasible completed trial by :func:`~flightlog.tune.objective.rank_key`."""
    done = [t for t in completed_trials(study) if feasible(t)]
    if not done:
        return None
    return min(done, key=lambda t: (rank_key(Metrics.from_dict(t.user_attrs["metrics"])), t.number))


def trial_table(study: Any, tune: TuneSpec) -> pd.DataFrame:
    """One row per completed trial: number, score, share, feasibility, best so far, values."""
    rows, best = [], math.nan
    for t in completed_trials(study):
        m = Metrics.from_dict(t.user_attrs["metrics"])
        ok = feasible(t)
        best = m.share if ok and not best >= m.share else best
        row: dict[str, Any] = {"trial": t.number, "score": t.value, "share": m.share,
                               "feasible": ok, "best_so_far": best,
                               "crashes": m.crashes / m.n,
                               "median_recovery_time": m.median_recovery_time,
                               "median_altitude_lost": m.median_altitude_lost}  # fmt: skip
        row.update({p.name: t.params[p.name] for p in tune.params})
        rows.append(row)
    return pd.DataFrame(rows)


class TrialProgress:
    """Trials done and the best so far: a bar on a terminal, a line per trial otherwise."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total, self.enabled = total, enabled
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> TrialProgress:
        if self.enabled and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeRemainingColumn,
            )

            self._bar = Progress(
                TextColumn("trials"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                TextColumn("{task.fields[best]}"), console=Console(stderr=True), transient=True,
            )  # fmt: skip
            self._bar.__enter__()
            self._task = self._bar.add_task("trials", total=self.total, best="")
        return self

    def update(self, done: int, text: str) -> None:
        """``done`` trials completed; ``text`` says the best so far."""
        if self._bar is not None:
            self._bar.update(self._task, completed=done, best=text)
        elif self.enabled:
            print(f"trial {done}/{self.total}: {text}", file=sys.stderr, flush=True)

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)


def _best_text(study: Any, label: str, base: Metrics) -> str:
    b = best_trial(study)
    if not completed_trials(study):
        return f"{label} {100 * base.share:.1f} % on the tuning throws"
    if b is None:
        return f"no feasible trial yet ({label} {100 * base.share:.1f} %)"
    m = Metrics.from_dict(b.user_attrs["metrics"])
    return f"best {100 * m.share:.1f} % (trial {b.number}; {label} {100 * base.share:.1f} %)"


def run_study(
    sweep: SweepSpec,
    tune: TuneSpec,
    out: Path,
    fly: Fly,
    slots: int = 1,
    resume: bool = False,
    force: bool = False,
    show_progress: bool = True,
) -> StudyResult:
    """Run (or finish, with ``resume``) the study of ``tune`` on ``sweep``'s throws in ``out``."""
    from optuna.distributions import FloatDistribution

    study = open_study(out, tune.study_key, resume, force)
    base = base_controller(sweep)
    label = baseline_label(base)
    tuning = balanced(dataclasses.replace(sweep, contenders=(Contender(label, base),)), slots)
    if "baseline" in study.user_attrs:
        baseline = Metrics.from_dict(study.user_attrs["baseline"])
    else:
        baseline = metrics(fly(tuning))
        study.set_user_attr("baseline", baseline.to_dict())
    dists = {p.name: FloatDistribution(p.low, p.high, log=p.log) for p in tune.params}
    start = {p.name: p.value_of(base) for p in tune.params}
    inside = all(v is not None and p.low <= v <= p.high for p, v in zip(tune.params, start.values(),
                                                                        strict=True))  # fmt: skip
    if not study.trials and inside:
        study.enqueue_trial(start, user_attrs={"start": label})
    _fail_stale(study)
    done = len(completed_trials(study))
    with TrialProgress(tune.trials, show_progress) as bar:
        bar.update(done, _best_text(study, label, baseline))
        while done < tune.trials:
            study.sampler = _sampler(tune, done)
            trial = study.ask(dists)
            params = tune.apply(base, trial.params)
            if params == base:
                m = baseline  # the starting controller: flown already, same throws
            else:
                m = metrics(
                    fly(dataclasses.replace(tuning, contenders=(Contender("trial", params),)))
                )
            trial.set_user_attr("metrics", m.to_dict())
            trial.set_user_attr("constraints", violations(m, tune.constraints, baseline))
            study.tell(trial, score(m))
            done += 1
            bar.update(done, _best_text(study, label, baseline))
    b = best_trial(study)
    if b is None:  # nothing met the constraints: keep the starting controller
        return StudyResult(study, baseline, label, base, base, None, {}, baseline,
                           trial_table(study, tune))  # fmt: skip
    return StudyResult(study, baseline, label, base, tune.apply(base, b.params), b.number,
                       dict(b.params), Metrics.from_dict(b.user_attrs["metrics"]),
                       trial_table(study, tune))  # fmt: skip
