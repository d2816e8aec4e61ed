"""Tuning the controller on the Monte Carlo envelope: ``flightlog tune TUNE.toml --out DIR``.

::

    from flightlog.tune import load_tune, run_study, flyer
    sweep, tune = load_tune("sample_logs/tune/tune.toml")
    with flyer(None, None) as (fly, slots):
        result = run_study(sweep, tune, Path("out/tune"), fly, slots)

Modules: :mod:`.spec` (the ``[tune]`` table), :mod:`.objective` (what a trial
scores), :mod:`.study` (the Optuna study, resume), :mod:`.validate` (the tuned set
and the starting one on throws drawn with another seed, paired intervals),
:mod:`.output` (the parameter file with its provenance, the sweep files that
replay a throw), :mod:`.report` (figures, ``index.html``, ``interactive.html``).
"""

from flightlog.tune.spec import TuneSpec, load_tune
from flightlog.tune.study import StudyResult, flyer, run_study

__all__ = ["StudyResult", "TuneSpec", "flyer", "load_tune", "run_study"]
