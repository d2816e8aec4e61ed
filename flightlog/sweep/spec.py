"""A Monte Carlo sweep file: what to vary, how, and which controllers to compare.

A sweep TOML file (every table optional; ranges are ``[low, high]``, drawn
uniformly; a single number fixes the value)::

    seed = 7                  # the sweep seed; throw i uses SeedSequence([seed, i])
    throws = 2000
    scenario = "paper-test-1" # base throw (built-in name or a scenario TOML path)
    duration = 5.0            # simulated seconds per throw, from the grab on
    chunk = 250               # throws per work unit (one batched plant call)

    [attitude]                # at release (the hand's pose), degrees
    mode = "uniform"          # uniform over all rotations, or "ranges" with:
    roll = [-45, 45]
    pitch = [-45, 45]
    yaw = [-180, 180]

    [spin]                    # body rate at release [rad/s]
    x = [-6, 6]
    y = [-6, 6]
    z = [-12, 12]

    [push]
    acceleration = [20, 35]   # peak hand acceleration [m/s^2]
    duration = [0.15, 0.35]   # [s]
    elevation = [30, 90]      # push direction above the horizon [deg]

    [release]
    height = [1.0, 2.5]       # [m]

    [sensors]
    gyro_noise = [0.0, 0.02]  # white noise std [rad/s]
    gyro_bias = [0.0, 0.05]   # std of each vehicle's constant gyro bias [rad/s]
    acc_noise = [0.0, 0.3]    # [m/s^2]

    [airframe]                # relative spread: value * (1 + U(-s, s))
    mass = 0.05
    inertia = 0.10
    k_f = 0.05

    [[compare]]               # each throw is flown by every entry (default: paper)
    label = "paper"
    variant = "paper"
    [[compare]]
    label = "robust"
    variant = "robust"
    params = "my-gains.toml"  # optional, relative to the sweep file

Draws depend only on (seed, throw index), never on the backend, the number of
workers or the chunking: the same file gives the same table.

Everything is checked before any work starts, and an error names the key:
ranges must be finite and inside their physical domain (:data:`RANGE_DOMAINS`:
a height above the ground, durations above zero, noise not negative, an
elevation within +-90 deg); the scenario must exist (a path is taken relative
to the sweep file, like ``params``) and the throws built from the corners of
the ranges must be valid scenarios (the release inside ``duration``, the push
above the ground).  :func:`flightlog.sweep.feasible.check_feasible` then
refuses a sweep that could not finish.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller import ControllerParams
from controller.config import read_toml
from controller.errors import ParameterError

Range = tuple[float, float]

RANGE_KEYS: dict[str, dict[str, Range]] = {
    "spin": {"x": (0.0, 0.0), "y": (0.0, 0.0), "z": (0.0, 0.0)},
    "push": {"acceleration": (25.0, 25.0), "duration": (0.25, 0.25), "elevation": (90.0, 90.0)},
    "release": {"height": (1.5, 1.5)},
    "sensors": {"gyro_noise": (0.0, 0.0), "gyro_bias": (0.0, 0.0), "acc_noise": (0.0, 0.0)},
}
"""Ranged tables and their defaults (a fixed value is a range of width 0)."""

RANGE_DOMAINS: dict[str, tuple[float, float, bool, str]] = {
    "push.acceleration": (0.0, math.inf, False, "m/s^2"),
    "push.duration": (0.0, math.inf, True, "s"),
    "push.elevation": (-90.0, 90.0, False, "deg"),
    "release.height": (0.0, math.inf, True, "m"),
    "sensors.gyro_noise": (0.0, math.inf, False, "rad/s"),
    "sensors.gyro_bias": (0.0, math.inf, False, "rad/s"),
    "sensors.acc_noise": (0.0, math.inf, False, "m/s^2"),
}
"""Physical domain of ranged keys: (low, high, low excluded, unit); others need only be finite."""

SCENARIO_KEYS = {
    "duration": "duration",
    "hand.release_height": "release.height",
    "hand.push_duration": "push.duration",
    "hand.push_acc": "push.acceleration",
    "hand.push_direction": "push.elevation",
}
"""A scenario parameter a drawn throw sets -> the sweep key that sets it."""

MAX_CHUNK = 100_000
"""Most throws in one work unit (its drawn and packed parameters live in one worker)."""

SPREAD_KEYS = ("mass", "inertia", "k_f")
TOP_KEYS = {"seed", "throws", "scenario", "duration", "chunk", "attitude", "airframe", "compare"}


@dataclass(frozen=True)
class Contender:
    """One controller configuration every throw is flown with."""

    label: str
    params: ControllerParams


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep file (see the module docstring)."""

    seed: int = 0
    throws: int = 100
    scenario: str = "paper-test-1"
    duration: float = 5.0
    chunk: int = 250
    attitude_mode: str = "uniform"
    attitude_ranges: dict[str, Range] = field(default_factory=dict)
    ranges: dict[str, dict[str, Range]] = field(default_factory=dict)
    spread: dict[str, float] = field(default_factory=dict)
    contenders: tuple[Contender, ...] = ()
    source_text: str = ""
    source_path: str = ""

    @property
    def n_chunks(self) -> int:
        """Number of work units."""
        return math.ceil(self.throws / self.chunk)

    def chunk_range(self, k: int) -> range:
        """Throw indices of chunk ``k``."""
        return range(k * self.chunk, min((k + 1) * self.chunk, self.throws))

    def digest(self) -> str:
        """Hash of everything that determines the results (for ``--resume``)."""
        blob = json.dumps(
            {
                "text": self.source_text,
                "params": [c.params.to_mapping() for c in self.contenders],
            },
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _range(key: str, value: Any) -> Range:
    if isinstance(value, bool):
        raise ParameterError(key, f"expected a number or [low, high], got {value!r}")
    if isinstance(value, (int, float)):
        lo = hi = float(value)
    elif (
        isinstance(value, (list, tuple))
        and len(value) == 2
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        lo, hi = float(value[0]), float(value[1])
    else:
        raise ParameterError(key, f"expected a number or [low, high], got {value!r}")
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise ParameterError(key, f"must be finite, got {value!r}")
    if lo > hi:
        raise ParameterError(key, f"low {lo} is above high {hi}")
    if key in RANGE_DOMAINS:
        low, high, strict, unit = RANGE_DOMAINS[key]
        if lo < low or (strict and lo == low) or hi > high:
            inside = f"> {low:g}" if strict else f">= {low:g}"
            if high < math.inf:
                inside = f"within [{low:g}, {high:g}]"
            raise ParameterError(key, f"must be {inside} {unit}, got {value!r}")
    return (lo, hi)


def _chunk_size(value: Any) -> int:
    n = _int("chunk", value, 1)
    if n > MAX_CHUNK:
        raise ParameterError("chunk", f"at most {MAX_CHUNK} throws per work unit, got {n}")
    return n


def _int(key: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(key, f"expected an integer >= {minimum}, got {value!r}")
    return value


def _contenders(entries: Any, base: Path) -> tuple[Contender, ...]:
    if entries is None:
        return (Contender("paper", ControllerParams()),)
    if not isinstance(entries, list) or not entries:
        raise ParameterError("compare", "expected a list of [[compare]] tables")
    out: list[Contender] = []
    for i, entry in enumerate(entries):
        key = f"compare[{i}]"
        if not isinstance(entry, Mapping):
            raise ParameterError(key, "expected a table")
        unknown = set(entry) - {"label", "variant", "params"}
        if unknown:
            raise ParameterError(
                f"{key}.{sorted(unknown)[0]}", "unknown key (label, variant, params)"
            )
        params = ControllerParams()
        if "params" in entry:
            params = ControllerParams.from_toml(base / str(entry["params"]))
        if "variant" in entry:
            params = params.replace(variant=str(entry["variant"]))
        label = str(entry.get("label", params.variant))
        out.append(Contender(label, params))
    labels = [c.label for c in out]
    if len(set(labels)) != len(labels):
        raise ParameterError("compare", f"labels must be unique, got {labels}")
    return tuple(out)


def parse_spec(data: Mapping[str, Any], base: Path = Path("."), text: str = "") -> SweepSpec:
    """Validate a TOML-shaped mapping; errors name the key."""
    for key in data:
        if key not in TOP_KEYS and key not in RANGE_KEYS:
            known = ", ".join(sorted(TOP_KEYS | set(RANGE_KEYS)))
            raise ParameterError(key, f"unknown key (known keys: {known})")
    ranges: dict[str, dict[str, Range]] = {}
    for table, defaults in RANGE_KEYS.items():
        given = data.get(table, {})
        if not isinstance(given, Mapping):
            raise ParameterError(table, "expected a table")
        for k in given:
            if k not in defaults:
                raise ParameterError(f"{table}.{k}", f"unknown key (known: {', '.join(defaults)})")
        ranges[table] = {k: _range(f"{table}.{k}", given.get(k, d)) for k, d in defaults.items()}
    att = data.get("attitude", {})
    if not isinstance(att, Mapping):
        raise ParameterError("attitude", "expected a table")
    mode = att.get("mode", "uniform" if not att else "ranges")
    if mode not in ("uniform", "ranges", "level"):
        raise ParameterError("attitude.mode", f"expected uniform, ranges or level, got {mode!r}")
    for k in att:
        if k not in ("mode", "roll", "pitch", "yaw"):
            raise ParameterError(f"attitude.{k}", "unknown key (mode, roll, pitch, yaw)")
    att_ranges = {k: _range(f"attitude.{k}", att.get(k, 0.0)) for k in ("roll", "pitch", "yaw")}
    spread_t = data.get("airframe", {})
    if not isinstance(spread_t, Mapping):
        raise ParameterError("airframe", "expected a table")
    spread: dict[str, float] = {}
    for k, v in spread_t.items():
        if k not in SPREAD_KEYS:
            raise ParameterError(f"airframe.{k}", f"unknown key (known: {', '.join(SPREAD_KEYS)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v < 1:
            raise ParameterError(
                f"airframe.{k}", f"expected a relative spread in [0, 1), got {v!r}"
            )
        spread[k] = float(v)
    duration = data.get("duration", 5.0)
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not math.isfinite(duration)
        or duration <= 0
    ):
        raise ParameterError("duration", f"expected a positive number of seconds, got {duration!r}")
    scenario = data.get("scenario", "paper-test-1")
    if not isinstance(scenario, str):
        raise ParameterError("scenario", "expected a built-in name or a TOML path")
    return SweepSpec(
        seed=_int("seed", data.get("seed", 0), 0),
        throws=_int("throws", data.get("throws", 100), 1),
        scenario=scenario,
        duration=float(duration),
        chunk=_chunk_size(data.get("chunk", 250)),
        attitude_mode=mode,
        attitude_ranges=att_ranges,
        ranges=ranges,
        spread=spread,
        contenders=_contenders(data.get("compare"), base),
        source_text=text or json.dumps(dict(data), sort_keys=True, default=str),
    )


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file, its scenario and the throws its ranges allow."""
    p = Path(path)
    data = read_toml(p)
    try:
        spec = parse_spec(data, base=p.parent, text=p.read_text())
        scenario = _scenario_source(spec.scenario, p.parent)
        spec = dataclasses.replace(spec, scenario=scenario, source_path=str(p))
        check_throws(spec)
    except ParameterError as err:
        raise ParameterError(f"{p}: {err.key}", err.reason) from None
    return spec


def _scenario_source(name: str, base: Path) -> str:
    """A built-in name as is; a path resolved against the sweep file's folder (then the
    working directory), absolute, so that any worker finds it."""
    from plant.builtin import BUILTIN

    if name in BUILTIN:
        return name
    for folder in (base, Path.cwd()):
        candidate = folder / name
        if candidate.is_file():
            return str(candidate.resolve())
    raise ParameterError(
        "scenario",
        f"{name!r} is neither a built-in ({', '.join(BUILTIN)}) nor a scenario file next to "
        "the sweep file",
    )


def _corners(spec: SweepSpec) -> list[tuple[str, dict[str, float]]]:
    """Drawn rows at the corners that stress a scenario most, with words for each: every
    range at its low end, at its high end, and the push that starts lowest (the strongest,
    longest and steepest push from the lowest release: the hand's travel grows with all
    three).  The push's start height is monotone in each range, so this corner is exact."""
    base = draw_throw(spec, 0)
    push, height = spec.ranges["push"], spec.ranges["release"]["height"][0]
    worst = (
        f"the strongest, longest, steepest push ({push['acceleration'][1]:g} m/s^2, "
        f"{push['duration'][1]:g} s, {push['elevation'][1]:g} deg) from the lowest release "
        f"({height:g} m)"
    )
    out = []
    for words, pick in (("the low end of every range", 0), ("the high end", 1), (worst, None)):
        row = dict(base)
        for table, keys in spec.ranges.items():
            for k, (lo, hi) in keys.items():
                row[f"{table}_{k}"] = (lo, hi)[pick] if pick is not None else (lo + hi) / 2
        if pick is None:
            for k in ("acceleration", "duration", "elevation"):
                row[f"push_{k}"] = push[k][1]
            row["release_height"] = height
        out.append((words, row))
    return out


def check_throws(spec: SweepSpec) -> None:
    """Build the scenario of each corner throw as a worker would; errors name the sweep key."""
    from flightlog.sweep.chunk import _scenario  # what a worker builds, so checked the same
    from plant.builtin import load_scenario

    base = load_scenario(spec.scenario)
    for words, row in _corners(spec):
        try:
            _scenario(base, pd.Series(row), spec.duration)
        except ParameterError as err:
            key = SCENARIO_KEYS.get(err.key, f"scenario ({err.key})")
            reason = f"the throw drawn at {words} is invalid: {err.reason}"
            raise ParameterError(key, reason) from None


def _uniform_quaternion(rng: np.random.Generator) -> np.ndarray:
    """Uniform over SO(3) (Shoemake's method), scalar first, positive scalar part."""
    u1, u2, u3 = rng.random(3)
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    q = np.array(
        [
            b * math.cos(2 * math.pi * u3),
            a * math.sin(2 * math.pi * u2),
            a * math.cos(2 * math.pi * u2),
            b * math.sin(2 * math.pi * u3),
        ]
    )
    return q if q[0] >= 0 else -q


def _euler_quaternion(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ]
    )


def draw_throw(spec: SweepSpec, index: int) -> dict[str, float]:
    """The drawn parameters of throw ``index`` (a function of (seed, index) only)."""
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
    row: dict[str, float] = {"throw": float(index), "seed": float(spec.seed)}
    if spec.attitude_mode == "uniform":
        q = _uniform_quaternion(rng)
    elif spec.attitude_mode == "level":
        q = np.array([1.0, 0.0, 0.0, 0.0])
    else:
        angles = [
            math.radians(rng.uniform(*spec.attitude_ranges[k])) for k in ("roll", "pitch", "yaw")
        ]
        q = _euler_quaternion(*angles)
    row.update({"q_w": q[0], "q_x": q[1], "q_y": q[2], "q_z": q[3]})
    for table, keys in spec.ranges.items():
        for k, (lo, hi) in keys.items():
            row[f"{table}_{k}"] = float(rng.uniform(lo, hi))
    row["gyro_bias_x"], row["gyro_bias_y"], row["gyro_bias_z"] = row[
        "sensors_gyro_bias"
    ] * rng.uniform(-1.0, 1.0, 3)
    for k in SPREAD_KEYS:
        s = spec.spread.get(k, 0.0)
        row[f"scale_{k}"] = float(1.0 + rng.uniform(-s, s))
    row["spin_norm"] = math.sqrt(row["spin_x"] ** 2 + row["spin_y"] ** 2 + row["spin_z"] ** 2)
    return row


def draw_chunk(spec: SweepSpec, k: int) -> pd.DataFrame:
    """Drawn parameters of every throw in chunk ``k``."""
    return pd.DataFrame([draw_throw(spec, i) for i in spec.chunk_range(k)])
