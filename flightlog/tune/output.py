"""What a study leaves in ``OUT``: the parameter files and the sweep files that replay a throw.

* ``tuned.toml``: every value of the tuned controller (:meth:`ControllerParams.to_toml`'s
  layout, so ``replay``, ``simulate``, ``compare`` take it with ``--params`` and a
  sweep with ``params = ...``), its provenance in comment lines at the top (the
  study, objective, seeds, validation figures): comments, so the file stays one
  that every command reads as it is;
* ``baseline.toml``: the controller the search started from, the same way;
* ``validation.toml`` and ``tuning.toml``: plain sweep files of the validation and
  the tuning throws flown by both, so ``flightlog sweep OUT/validation.toml
  --replay N --out DIR`` flies throw N of the validation with each controller.
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import tomli_w

from controller import ControllerParams
from flightlog.fileio import atomic_path
from flightlog.sweep.feasible import scenario_source
from flightlog.sweep.load import load_spec
from flightlog.sweep.spec import SweepSpec
from flightlog.tune.spec import TuneSpec, sweep_data

TUNED_LABEL = "tuned"
"""The tuned controller's label in the validation table and the sweep files."""

LOSSES_SHOWN = 10
"""Lost validation throws listed in the reports (all of them go to ``losses.csv``)."""


def replay_command(out: Path, throw: int) -> str:
    """The command that flies validation throw ``throw`` with both controllers."""
    f = shlex.quote(str(out / "validation.toml"))
    return f"flightlog sweep {f} --replay {throw} --out out/throw-{throw}"


def write_params(path: Path, params: ControllerParams, header: Sequence[str] = ()) -> None:
    """``params`` as a complete parameter file, ``header`` lines as comments above it."""
    text = "".join(f"# {line}\n" for line in header) + tomli_w.dumps(params.to_mapping())
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def _sweep_file(path: Path, data: dict[str, Any], base_dir: Path, seed: int, throws: int,
                label: str) -> None:  # fmt: skip
    d = {k: v for k, v in data.items() if k not in ("compare", "tune")}
    d["scenario"] = scenario_source(str(d.get("scenario", "paper-test-1")), base_dir)
    d["seed"], d["throws"] = seed, throws
    d["compare"] = [{"label": label, "params": "baseline.toml"},
                    {"label": TUNED_LABEL, "params": "tuned.toml"}]  # fmt: skip
    head = ("# written by flightlog tune: both controllers on these throws; replay one with\n"
            f"#   flightlog sweep {path.name} --replay THROW --out DIR\n")  # fmt: skip
    with atomic_path(path) as tmp:
        tmp.write_text(head + tomli_w.dumps(d))


def write_sweeps(out: Path, tune_file: Path, sweep: SweepSpec, tune: TuneSpec,
                 label: str) -> tuple[SweepSpec, SweepSpec]:  # fmt: skip
    """``OUT/tuning.toml`` and ``OUT/validation.toml`` (needs ``OUT/baseline.toml`` and
    ``OUT/tuned.toml``); both loaded back as the sweeps they are."""
    data, _ = sweep_data(tune_file)
    _sweep_file(out / "tuning.toml", data, tune_file.parent, sweep.seed, sweep.throws, label)
    vdata, vdir = data, tune_file.parent
    if tune.validation_sweep is not None:
        vdata, vdir = sweep_data_any(tune.validation_sweep), tune.validation_sweep.parent
    _sweep_file(out / "validation.toml", vdata, vdir, tune.validation_seed,
                tune.validation_throws, label)  # fmt: skip
    tuning, validation = load_spec(out / "tuning.toml"), load_spec(out / "validation.toml")
    return tuning, validation


def sweep_data_any(path: Path) -> dict[str, Any]:
    """A sweep file's mapping, with or without a ``[tune]`` table."""
    from controller.config import read_toml

    data = read_toml(path)
    data.pop("tune", None)
    return data


def same_throws(a: SweepSpec, b: SweepSpec) -> bool:
    """Whether two sweeps draw the same throws (everything but the contenders equal)."""
    keep = ("seed", "throws", "scenario", "duration", "attitude_mode", "attitude_ranges",
            "ranges", "spread", "gps_fraction", "gps", "lift")  # fmt: skip
    return all(getattr(a, k) == getattr(b, k) for k in keep)


def provenance(*, study: str, trial: int | None, trials: int, tune_file: Path, objective: str,
               constraints: Sequence[str], seed: int, tuning: SweepSpec, validation: SweepSpec,
               changes: Sequence[str], tuning_line: str, validation_lines: Sequence[str],
               sampler: str) -> list[str]:  # fmt: skip
    """The comment lines at the top of ``tuned.toml``."""
    which = "no trial met the constraints: the starting controller" if trial is None else (
        f"trial {trial} of {trials}")  # fmt: skip
    return [
        f"flightlog tune: {which}, study {study}",
        f"tune file: {tune_file}",
        "objective: share 'recovered and flew on' (ties: lower median recovery time, then less "
        "altitude lost)" + (f"; constraints: {', '.join(constraints)}" if constraints else ""),
        f"search: {sampler}, seed {seed}",
        f"tuning throws: {tuning.throws}, sweep seed {tuning.seed}; validation throws: "
        f"{validation.throws}, sweep seed {validation.seed}"
        + (f" ({validation.source_path})" if validation.source_path else ""),
        f"changed: {'; '.join(changes) if changes else 'nothing'}",
        f"tuning: {tuning_line}",
        *[f"validation: {line}" for line in validation_lines],
    ]
