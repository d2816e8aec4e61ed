"""A tune file: a sweep file's throws plus a ``[tune]`` table saying what to search.

Everything outside ``[tune]`` is a sweep file (:mod:`flightlog.sweep.spec`): it
draws the tuning throws and names, in at most one ``[[compare]]`` entry of the
paper's controller, the controller the search starts from (default: the default
controller with Table I's gains).  The ``[tune]`` table::

    [tune]
    trials = 40                # the budget: completed trials (Table I is the first)
    seed = 1                   # the sampler's seed (the throws use the sweep's `seed`)
    startup = 10               # random trials before TPE models the results
    objective = "recovered"    # the share "recovered and flew on" (the only objective);
                               # ties: lower median recovery time, then less altitude lost
    constraints = ["crashes <= table1"]   # METRIC <= or >= BOUND, BOUND a number or table1

    [tune.params]              # ControllerParams' gains and recovery settings, by field name
    K_p.xy = { low = 1.0, high = 12.0, log = true }   # roll and pitch together (x, y, z, xy)
    K_d1 = { low = 0.02, high = 0.3, log = true }     # a vector without axis: all three
    alpha_mu = [12.0, 25.0]                           # [low, high]: uniform

    [tune.validation]          # throws the search never sees
    seed = 6                   # default: the sweep's seed + 1 (must differ from it)
    throws = 2000              # default: as many as the sweep
    sweep = "other.toml"       # optional: another sweep file's distributions (its seed
                               # and [[compare]] are not used)

Parameters are the fields of :class:`controller.params.Gains` (``alpha_a`` ...
``K_d2``) and :class:`controller.params.Recovery` (``F_min_weight`` ...); a vector
gain takes an axis suffix (``.x``, ``.y``, ``.z``, ``.xy``), without one every axis
gets the same value.  Constraint metrics (:data:`METRICS`): ``crashes``,
``diverged`` (shares of the throws, a number bound is a fraction), and
``median_recovery_time`` [s], ``median_altitude_lost`` [m]; ``table1`` is the
starting controller's value on the same tuning throws.

Every error names its key (``tune.params.K_p.xy.low``) and is raised before any work.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller import ControllerParams
from controller.config import read_toml
from controller.errors import ParameterError
from controller.params import Gains, Recovery
from flightlog.sweep.spec import SweepSpec, parse_spec

AXES: dict[str, tuple[int, ...]] = {"x": (0,), "y": (1,), "z": (2,), "xy": (0, 1)}
"""Axis suffixes of a vector gain and the components they set."""

GROUPS: dict[str, type[Any]] = {"gains": Gains, "recovery": Recovery}
"""Where a tunable field lives in :class:`ControllerParams`."""

OBJECTIVES = ("recovered",)
"""Objectives: ``recovered`` maximises the share "recovered and flew on"."""

METRICS: dict[str, str] = {
    "crashes": "share of throws with a crash (before or after a recovery)",
    "diverged": "share of throws whose simulation diverged",
    "median_recovery_time": "median time from release to recovery [s]",
    "median_altitude_lost": "median altitude lost before recovery [m]",
}
"""Constraint metrics."""

BASELINE_WORDS = ("table1", "baseline")
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_]+)\s*(<=|>=)\s*(\S+)\s*$")
TUNE_KEYS = {"trials", "seed", "startup", "objective", "constraints", "params", "validation"}
VALIDATION_KEYS = {"seed", "throws", "sweep"}


def _fields(group: type[Any]) -> dict[str, Any]:
    return {f.name: f.default for f in dataclasses.fields(group)}


@dataclass(frozen=True)
class SearchParam:
    """One searched parameter: ``group.field`` (components ``axes`` of a vector), its range."""

    name: str
    group: str
    field: str
    axes: tuple[int, ...] | None
    low: float
    high: float
    log: bool

    def value_of(self, params: ControllerParams) -> float | None:
        """The value ``params`` has for this parameter (None: its axes differ)."""
        v = getattr(getattr(params, self.group), self.field)
        if self.axes is None and not isinstance(v, tuple):
            return float(v)
        comps = {float(v[i]) for i in (self.axes or (0, 1, 2))}
        return comps.pop() if len(comps) == 1 else None


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` (or ``>=``); ``bound`` None: the starting controller's value."""

    text: str
    metric: str
    op: str
    bound: float | None


@dataclass(frozen=True)
class TuneSpec:
    """A parsed ``[tune]`` table (see the module docstring)."""

    params: tuple[SearchParam, ...]
    trials: int = 40
    seed: int = 0
    startup: int = 10
    objective: str = "recovered"
    constraints: tuple[Constraint, ...] = ()
    validation_seed: int = 1
    validation_throws: int = 100
    validation_sweep: Path | None = None
    study_key: str = ""
    """Hash of what a trial's result depends on (the throws, the starting controller, the
    search; not ``trials`` nor the validation): ``--resume`` continues only the same study."""

    def apply(self, base: ControllerParams, values: Mapping[str, float]) -> ControllerParams:
        """``base`` with every searched parameter set to ``values[name]``."""
        changes: dict[str, dict[str, Any]] = {g: {} for g in GROUPS}
        for p in self.params:
            cur = changes[p.group].get(p.field, getattr(getattr(base, p.group), p.field))
            v = float(values[p.name])
            if isinstance(cur, tuple):
                cur = tuple(v if (p.axes is None or i in p.axes) else c for i, c in enumerate(cur))
            else:
                cur = v
            changes[p.group][p.field] = cur
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # F_min below m alpha_a: the throws judge it
            return base.replace(
                gains=dataclasses.replace(base.gains, **changes["gains"]),
                recovery=dataclasses.replace(base.recovery, **changes["recovery"]),
            )


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(key, f"expected a finite number, got {value!r}")
    return float(value)


def _int(key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(key, f"expected an integer >= {minimum}, got {value!r}")
    return value


def _target(name: str) -> tuple[str, str, tuple[int, ...] | None]:
    field, _, axis = name.partition(".")
    for group, cls in GROUPS.items():
        defaults = _fields(cls)
        if field not in defaults:
            continue
        vector = isinstance(defaults[field], tuple)
        if axis and not vector:
            raise ParameterError(f"tune.params.{name}", f"{field} is a scalar: no axis suffix")
        if axis and axis not in AXES:
            raise ParameterError(f"tune.params.{name}", f"unknown axis {axis!r} (x, y, z, xy)")
        return group, field, (AXES[axis] if axis else None) if vector else None
    known = ", ".join([*_fields(Gains), *_fields(Recovery)])
    raise ParameterError(f"tune.params.{name}", f"unknown parameter (known: {known})")


def _search_param(name: str, value: Any) -> SearchParam:
    key = f"tune.params.{name}"
    group, field, axes = _target(name)
    log = False
    if isinstance(value, Mapping):
        unknown = set(value) - {"low", "high", "log"}
        if unknown:
            raise ParameterError(f"{key}.{sorted(unknown)[0]}", "unknown key (low, high, log)")
        for k in ("low", "high"):
            if k not in value:
                raise ParameterError(f"{key}.{k}", "missing")
        lo, hi = _number(f"{key}.low", value["low"]), _number(f"{key}.high", value["high"])
        log = value.get("log", False)
        if not isinstance(log, bool):
            raise ParameterError(f"{key}.log", f"expected true or false, got {log!r}")
    elif isinstance(value, list) and len(value) == 2:
        lo, hi = _number(f"{key}[0]", value[0]), _number(f"{key}[1]", value[1])
    else:
        raise ParameterError(key, f"expected [low, high] or {{ low, high, log }}, got {value!r}")
    if not lo < hi:
        raise ParameterError(key, f"low {lo:g} must be below high {hi:g}")
    if log and lo <= 0:
        raise ParameterError(f"{key}.low", f"a log-uniform range needs low > 0, got {lo:g}")
    return SearchParam(name, group, field, axes, lo, hi, log)


def _flatten(params: Mapping[str, Any]) -> dict[str, Any]:
    """``K_p.xy = {...}`` parses as ``{"K_p": {"xy": {...}}}``: back to dotted names."""
    out: dict[str, Any] = {}
    for name, value in params.items():
        if isinstance(value, Mapping) and value and set(value) <= set(AXES):
            for axis, sub in value.items():
                out[f"{name}.{axis}"] = sub
        else:
            out[name] = value
    return out


def _constraint(i: int, text: Any) -> Constraint:
    key = f"tune.constraints[{i}]"
    if not isinstance(text, str):
        raise ParameterError(key, f"expected a string like 'crashes <= table1', got {text!r}")
    m = _CONSTRAINT.match(text)
    if not m:
        raise ParameterError(key, f"expected 'METRIC <= BOUND' or 'METRIC >= BOUND', got {text!r}")
    metric, op, rhs = m.groups()
    if metric not in METRICS:
        raise ParameterError(key, f"unknown metric {metric!r} (known: {', '.join(METRICS)})")
    bound: float | None = None
    if rhs.lower() not in BASELINE_WORDS:
        try:
            bound = float(rhs)
        except ValueError:
            raise ParameterError(key, f"bound {rhs!r} is neither a number nor table1") from None
        if not math.isfinite(bound):
            raise ParameterError(key, f"bound must be finite, got {rhs!r}")
    return Constraint(text.strip(), metric, op, bound)


def _check_ranges(params: tuple[SearchParam, ...], base: ControllerParams) -> None:
    """Every corner of the box must be a valid parameter set (errors name the parameter)."""
    probe = TuneSpec(params=params)
    for p in params:
        for end, v in (("low", p.low), ("high", p.high)):
            values = {q.name: (v if q is p else q.low) for q in params}
            try:
                probe.apply(base, values)
            except ParameterError as err:
                raise ParameterError(f"tune.params.{p.name}.{end}", err.reason) from None


def parse_tune(table: Any, base_dir: Path, sweep: SweepSpec) -> TuneSpec:
    """Validate a ``[tune]`` table against the sweep it tunes; errors name the key."""
    if not isinstance(table, Mapping):
        raise ParameterError("tune", "expected a table")
    for k in table:
        if k not in TUNE_KEYS:
            raise ParameterError(
                f"tune.{k}", f"unknown key (known: {', '.join(sorted(TUNE_KEYS))})"
            )
    raw = table.get("params")
    if not isinstance(raw, Mapping) or not raw:
        raise ParameterError("tune.params", "expected a table naming at least one parameter")
    params = tuple(_search_param(n, v) for n, v in _flatten(raw).items())
    seen: dict[tuple[str, str, int], str] = {}
    for p in params:
        for a in p.axes or (0, 1, 2):
            if (p.group, p.field, a) in seen:
                prior = seen[(p.group, p.field, a)]
                raise ParameterError(f"tune.params.{p.name}", f"sets what {prior} sets")
            seen[(p.group, p.field, a)] = p.name
    base = base_controller(sweep)
    _check_ranges(params, base)
    objective = table.get("objective", "recovered")
    if objective not in OBJECTIVES:
        raise ParameterError("tune.objective", f"unknown {objective!r} (known: {OBJECTIVES})")
    cons = table.get("constraints", [])
    if isinstance(cons, str):
        cons = [cons]
    if not isinstance(cons, list):
        raise ParameterError("tune.constraints", "expected a list of strings")
    trials = _int("tune.trials", table.get("trials", 40), 1)
    val = table.get("validation", {})
    if not isinstance(val, Mapping):
        raise ParameterError("tune.validation", "expected a table")
    for k in val:
        if k not in VALIDATION_KEYS:
            raise ParameterError(f"tune.validation.{k}", "unknown key (seed, throws, sweep)")
    other: Path | None = None
    other_seed: int | None = None
    if "sweep" in val:
        if not isinstance(val["sweep"], str):
            raise ParameterError("tune.validation.sweep", "expected a sweep file path")
        other = (base_dir / val["sweep"]).resolve()
        if not other.is_file():
            raise ParameterError("tune.validation.sweep", f"{val['sweep']!r}: file not found")
        vdata = {k: v for k, v in read_toml(other).items() if k not in ("tune", "compare")}
        try:
            other_seed = parse_spec(vdata, base=other.parent).seed
        except ParameterError as err:
            raise ParameterError(f"tune.validation.sweep ({other.name}): {err.key}",
                                 err.reason) from None  # fmt: skip
    default_seed = sweep.seed + 1 if other_seed is None else other_seed
    vseed = _int("tune.validation.seed", val.get("seed", default_seed), 0)
    if vseed == sweep.seed:
        raise ParameterError("tune.validation.seed", f"{vseed} is the tuning throws' seed: the "
                             "validation throws must be drawn with another")  # fmt: skip
    return TuneSpec(
        params=params,
        trials=trials,
        seed=_int("tune.seed", table.get("seed", 0), 0),
        startup=_int("tune.startup", table.get("startup", min(10, max(1, trials // 4))), 1),
        objective=str(objective),
        constraints=tuple(_constraint(i, c) for i, c in enumerate(cons)),
        validation_seed=vseed,
        validation_throws=_int("tune.validation.throws", val.get("throws", sweep.throws), 1),
        validation_sweep=other,
    )


def base_controller(sweep: SweepSpec) -> ControllerParams:
    """The controller the search starts from: the sweep's one paper-controller entry."""
    if len(sweep.contenders) != 1 or sweep.contenders[0].strategy is not None:
        raise ParameterError(
            "compare", "a tune file names at most one [[compare]] entry, of the paper's "
            "controller: the controller the search starts from",
        )  # fmt: skip
    return sweep.contenders[0].params


def baseline_label(params: ControllerParams) -> str:
    """``Table I`` when ``params`` has the paper's gains and recovery settings, else
    ``baseline``."""
    return "Table I" if (params.gains, params.recovery) == (Gains(), Recovery()) else "baseline"


def sweep_data(path: Path) -> tuple[dict[str, Any], Any]:
    """The sweep part of a tune file (a TOML mapping) and its ``[tune]`` table."""
    data = read_toml(path)
    if "tune" not in data:
        raise ParameterError(f"{path}: tune", "no [tune] table (a tune file is a sweep file "
                             "with one; see flightlog/tune/spec.py)")  # fmt: skip
    tune = data.pop("tune")
    return data, tune


def load_tune(path: str | Path) -> tuple[SweepSpec, TuneSpec]:
    """Read and validate a tune file: its sweep (as :func:`~flightlog.sweep.load_spec`) and
    its ``[tune]`` table."""
    from flightlog.sweep.feasible import check_throws, scenario_source

    p = Path(path)
    data, table = sweep_data(p)
    try:
        spec = parse_spec(data, base=p.parent, text=p.read_text())
        spec = dataclasses.replace(
            spec, scenario=scenario_source(spec.scenario, p.parent), source_path=str(p)
        )
        check_throws(spec)
        tune = parse_tune(table, p.parent, spec)
    except ParameterError as err:
        raise ParameterError(f"{p}: {err.key}", err.reason) from None
    search = {k: v for k, v in table.items() if k not in ("trials", "validation")}
    blob = json.dumps(
        {"sweep": data, "scenario": spec.scenario, "base": base_controller(spec).to_mapping(),
         "tune": search},
        sort_keys=True, default=str,
    )  # fmt: skip
    key = hashlib.sha256(blob.encode()).hexdigest()[:16]
    return spec, dataclasses.replace(tune, study_key=key)
