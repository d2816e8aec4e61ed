"""A Monte Carlo sweep file: what to vary, how, and which controllers to compare.

A sweep TOML file (every table optional; ranges are ``[low, high]``, drawn
uniformly; a single number fixes the value)::

    seed = 7                  # the sweep seed; throw i uses SeedSequence([seed, i])
    throws = 2000
    scenario = "paper-test-1" # base throw (built-in name or a scenario TOML path)
    duration = 5.0            # simulated seconds per throw, from the grab on
    lift = 0.5                # seconds the hand takes from the ground to the hold point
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
    esc_startup = [0.1, 1.0]  # absolute [s]: the ESCs' start-up, drawn per throw
    tau_motor = [0.015, 0.03] # absolute [s]: the rotors' time constant, drawn per throw

    [gps]                     # the contenders' GPS receiver (sim.contenders.Gps)
    fraction = 0.5            # share of throws flown with GPS fixes (drawn per throw)
    position_noise = 0.5      # [m]
    velocity_noise = 0.1      # [m/s]
    rate = 5.0                # [Hz]

    [[compare]]               # each throw is flown by every entry (default: the
    label = "paper"           # default controller, paper-errata-gated)
    variant = "paper"         # "default": controller.params.DEFAULT_VARIANT
    [[compare]]
    label = "errata-gated"
    variant = "paper-errata-gated"
    params = "my-gains.toml"  # optional, relative to the sweep file
    [[compare]]               # a throw-mode contender (sim.contenders) instead
    label = "ardupilot-throw"
    contender = "ardupilot-throw"   # or "px4-throw"
    settings = { THROW_MOT_START = 1, setting = "2026" }   # its parameters, by name

Draws depend only on (seed, throw index), never on the backend, the number of
workers or the chunking: the same file gives the same table.

Everything is checked before any work starts, and an error names the key:
ranges must be finite and inside their physical domain (:data:`RANGE_DOMAINS`:
a height above the ground, durations above zero, noise not negative, an
elevation within +-90 deg); the scenario must exist (a path is taken relative
to the sweep file, like ``params``) and the throws built from the corners of
the ranges must be valid scenarios (the release inside ``duration``, the push
above the ground; :mod:`flightlog.sweep.feasible` has these checks, and
:func:`~flightlog.sweep.feasible.check_feasible` that refuses a sweep that
could not finish).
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
from controller.config import from_mapping
from controller.errors import ParameterError
from controller.params import DEFAULT_VARIANT
from sim.contenders import Gps, Strategy, strategy_from, strategy_mapping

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

MAX_CHUNK = 100_000
"""Most throws in one work unit (its drawn and packed parameters live in one worker)."""

SPREAD_KEYS = ("mass", "inertia", "k_f")
ABSOLUTE_KEYS: dict[str, tuple[float, bool]] = {
    "esc_startup": (0.0, False),
    "tau_motor": (0.0, True),
}
"""``[airframe]`` keys drawn as values [s], not spreads: (lowest, lowest excluded).  A throw's
drawn value replaces every contender's airframe value (all fly the same hardware); when a
sweep does not give one, each contender keeps its own airframe's and the results table says
which."""
TOP_KEYS = {
    "seed", "throws", "scenario", "duration", "chunk", "attitude", "airframe", "compare", "gps",
    "lift",
}  # fmt: skip


@dataclass(frozen=True)
class Contender:
    """One controller configuration every throw is flown with.

    ``strategy`` is a throw-mode contender (:mod:`sim.contenders`) flying instead of
    the paper's controller; ``params`` then gives the airframe it flies and the
    recovery test its verdict is judged by.
    """

    label: str
    params: ControllerParams
    strategy: Strategy | None = None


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
    airframe_ranges: dict[str, Range] = field(default_factory=dict)
    contenders: tuple[Contender, ...] = ()
    source_text: str = ""
    gps_fraction: float = 1.0
    gps: Gps = field(default_factory=Gps)
    lift: float = 0.5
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
                "strategies": [
                    None if c.strategy is None else strategy_mapping(c.strategy)
                    for c in self.contenders
                ],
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
        return (Contender(DEFAULT_VARIANT, ControllerParams()),)
    if not isinstance(entries, list) or not entries:
        raise ParameterError("compare", "expected a list of [[compare]] tables")
    out: list[Contender] = []
    for i, entry in enumerate(entries):
        key = f"compare[{i}]"
        if not isinstance(entry, Mapping):
            raise ParameterError(key, "expected a table")
        unknown = set(entry) - {"label", "variant", "params", "contender", "settings"}
        if unknown:
            raise ParameterError(
                f"{key}.{sorted(unknown)[0]}",
                "unknown key (label, variant, params, contender, settings)",
            )
        params = ControllerParams()
        if "params" in entry:
            params = ControllerParams.from_toml(base / str(entry["params"]))
        default_label = params.variant
        if "variant" in entry:
            variant = str(entry["variant"])
            if variant == "default":
                variant, default_label = DEFAULT_VARIANT, f"default ({DEFAULT_VARIANT})"
            else:
                default_label = variant
            params = params.replace(variant=variant)
        strategy = None
        name = entry.get("contender", "paper")
        if not isinstance(name, str):
            raise ParameterError(f"{key}.contender", f"expected a name, got {name!r}")
        settings = entry.get("settings", {})
        if not isinstance(settings, Mapping):
            raise ParameterError(f"{key}.settings", "expected a table of parameters")
        if name != "paper":
            if "variant" in entry:
                raise ParameterError(f"{key}.variant", f"a variant of the paper's controller, "
                                     f"not of {name!r}")  # fmt: skip
            strategy = strategy_from(name, settings, prefix=f"{key}.settings")
            default_label = name
        elif settings:
            raise ParameterError(f"{key}.settings", "only a throw-mode contender takes settings")
        label = str(entry.get("label", default_label))
        out.append(Contender(label, params, strategy))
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
    airframe_ranges: dict[str, Range] = {}
    for k, v in spread_t.items():
        if k in ABSOLUTE_KEYS:
            lo, hi = _range(f"airframe.{k}", v)
            low, strict = ABSOLUTE_KEYS[k]
            if lo < low or (strict and lo == low):
                raise ParameterError(
                    f"airframe.{k}", f"must be {'>' if strict else '>='} {low:g} s, got {v!r}"
                )
            airframe_ranges[k] = (lo, hi)
            continue
        if k not in SPREAD_KEYS:
            known = ", ".join((*SPREAD_KEYS, *ABSOLUTE_KEYS))
            raise ParameterError(f"airframe.{k}", f"unknown key (known: {known})")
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
    gps_t = data.get("gps", {})
    if not isinstance(gps_t, Mapping):
        raise ParameterError("gps", "expected a table")
    gps_t = dict(gps_t)
    fraction = gps_t.pop("fraction", 1.0)
    if (
        isinstance(fraction, bool)
        or not isinstance(fraction, (int, float))
        or not 0 <= fraction <= 1
    ):
        raise ParameterError("gps.fraction", f"expected a share in [0, 1], got {fraction!r}")
    gps = from_mapping(Gps, gps_t, prefix="gps")
    lift = data.get("lift", 0.5)
    if (
        isinstance(lift, bool)
        or not isinstance(lift, (int, float))
        or not math.isfinite(lift)
        or lift <= 0
    ):
        raise ParameterError("lift", f"expected a positive number of seconds, got {lift!r}")
    if float(duration) <= 0.5 + float(lift):
        raise ParameterError("duration", f"ends before the release (lift {lift} s, push from "
                             f"{0.3 + lift:g} s)")  # fmt: skip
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
        airframe_ranges=airframe_ranges,
        contenders=_contenders(data.get("compare"), base),
        source_text=text or json.dumps(dict(data), sort_keys=True, default=str),
        gps_fraction=float(fraction),
        gps=gps,
        lift=float(lift),
    )


LIFT_ACC = 0.4 * 9.81
"""[m/s^2] the sweep's lift to the hold point accelerates at most this much (0.4 g: the
accelerometer reads 0.6-1.4 g, neither a launch (> 2 g) nor a free fall (< 0.5 g))."""
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)
"""Peak of s''(u) for the minimum-jerk lift s(u) = 10u^3 - 15u^4 + 6u^5."""


def throw_scenario(base: Any, row: dict[str, Any], duration: float, lift: float = 0.5) -> Any:
    """The drawn throw (a row of :func:`draw_throw`) as a Scenario, as a worker builds it."""
    elev = math.radians(row["push_elevation"])
    q = (row["q_w"], row["q_x"], row["q_y"], row["q_z"])
    hand = dataclasses.replace(
        base.hand,
        t_grab=0.2,
        t_lift=lift,
        t_push=0.3 + lift,
        hold_attitude=q,
        push_duration=row["push_duration"],
        push_acc=row["push_acceleration"],
        push_direction=(math.cos(elev), 0.0, math.sin(elev)),
        spin=(row["spin_x"], row["spin_y"], row["spin_z"]),
        spin_time=0.0,  # the drawn spin is reached at release, spun up during the push
        release_height=row["release_height"],
    )
    rise = math.hypot(*hand.hold_point())
    t_lift = max(lift, math.sqrt(MIN_JERK_PEAK * rise / LIFT_ACC))
    hand = dataclasses.replace(hand, t_lift=t_lift, t_push=0.3 + t_lift)
    duration += t_lift - lift
    sensors = dataclasses.replace(
        base.sensors,
        gyro_noise=row["sensors_gyro_noise"],
        gyro_bias=row["sensors_gyro_bias"],
        acc_noise=row["sensors_acc_noise"],
    )
    pilot = dataclasses.replace(base.pilot, t_land=duration + 100.0)
    return base.replace(duration=duration, hand=hand, sensors=sensors, pilot=pilot)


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
    row["gps"] = float(rng.random() < spec.gps_fraction)  # drawn late: earlier draws unchanged
    for k in ABSOLUTE_KEYS:  # drawn after the gps (earlier draws unchanged); NaN: not drawn
        u = float(rng.random())
        if k in spec.airframe_ranges:
            lo, hi = spec.airframe_ranges[k]
            row[k] = lo + u * (hi - lo)
        else:
            row[k] = math.nan
    return row


def draw_chunk(spec: SweepSpec, k: int) -> pd.DataFrame:
    """Drawn parameters of every throw in chunk ``k``."""
    return pd.DataFrame([draw_throw(spec, i) for i in spec.chunk_range(k)])
