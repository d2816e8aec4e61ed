"""One work unit of a sweep: draw its throws, fly them as one batch, tabulate the outcomes.

Runs on a Dask worker (or inline).  Each drawn throw becomes a
:class:`plant.scenario.Scenario` and a perturbed :class:`controller.Airframe`;
every contender flies the same throws with the same per-throw noise seed, so
differences between contenders are the controller's alone.  A throw that
diverges is an outcome row (``diverged``, ``reason``), never an exception.

Mapping of the drawn parameters onto the scenario (documented choices):

* the drawn attitude is the hand's attitude before the push (``hand.hold_attitude``);
* the push direction has the drawn elevation above the horizon, towards +x;
* the drawn spin is spun up during the push (``hand.spin_time = 0``), whatever the
  base scenario does;
* the timeline is compressed for sweeps: grab at 0.2 s, lift 0.5 s, push at
  0.8 s, and the run lasts ``duration`` seconds in all; the pilot does not land
  within it.  A hold point higher than 0.5 m is lifted more slowly, so that the
  lift's peak acceleration (min-jerk: 5.77 h / T^2) stays below :data:`LIFT_ACC`
  and the controller does not take the lift for a launch (a 2 m lift in 0.5 s
  reads 5 g and latched gamma_mu in the hand, starting the motors before the
  throw); the push and the run's end move later by the extra lift time;
* the airframe's mass, inertia and thrust coefficient are scaled by the drawn
  factors; ``f_max`` scales with ``k_f`` (same rotor speed limit).
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

import numpy as np
import pandas as pd

from controller import Airframe
from flightlog.sweep.spec import SweepSpec, draw_chunk
from sim import outcome as O

FAULT_ENV = "FLIGHTLOG_SWEEP_KILL_CHUNK"
"""Test hook: ``"K:MARKER"`` makes the worker running chunk ``K`` die (``os._exit``)
the first time, creating file ``MARKER`` so the rerun succeeds.  Used by the
test that a dead worker costs only its chunk."""

OUTCOME_COLUMNS = (
    "outcome",
    "launched",
    "recovered",
    "time_to_recover",
    "altitude_lost",
    "min_height",
    "crashed",
    "impact_speed",
    "settled_error",
    "diverged",
    "reason",
    "free_fall_duration",
    "t_release",
    "t_contact",
    "landed",
    "max_rate",
)
"""Outcome columns of a sweep table; ``outcome`` is the :data:`sim.outcome.CATEGORIES` entry
(:func:`sim.outcome.classify` of ``launched``, ``recovered``, ``crashed``, ``diverged``)."""


def _maybe_die(k: int) -> None:
    spec = os.environ.get(FAULT_ENV)
    if not spec:
        return
    chunk, _, marker = spec.partition(":")
    if int(chunk) == k and not os.path.exists(marker):
        with open(marker, "w") as fh:
            fh.write("killed once\n")
        os._exit(17)


LIFT_ACC = 0.4 * 9.81
"""[m/s^2] the sweep's lift to the hold point accelerates at most this much (0.4 g: the
accelerometer reads 0.6-1.4 g, neither a launch (> 2 g) nor a free fall (< 0.5 g))."""
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)
"""Peak of s''(u) for the minimum-jerk lift s(u) = 10u^3 - 15u^4 + 6u^5."""


def _scenario(base: Any, row: pd.Series, duration: float) -> Any:
    """The drawn throw as a Scenario."""
    elev = math.radians(row["push_elevation"])
    q = (row["q_w"], row["q_x"], row["q_y"], row["q_z"])
    hand = dataclasses.replace(
        base.hand,
        t_grab=0.2,
        t_lift=0.5,
        t_push=0.8,
        hold_attitude=q,
        push_duration=row["push_duration"],
        push_acc=row["push_acceleration"],
        push_direction=(math.cos(elev), 0.0, math.sin(elev)),
        spin=(row["spin_x"], row["spin_y"], row["spin_z"]),
        spin_time=0.0,  # the drawn spin is reached at release, spun up during the push
        release_height=row["release_height"],
    )
    rise = math.hypot(*hand.hold_point())
    t_lift = max(0.5, math.sqrt(MIN_JERK_PEAK * rise / LIFT_ACC))
    extra = t_lift - 0.5
    hand = dataclasses.replace(hand, t_lift=t_lift, t_push=0.8 + extra)
    duration += extra
    sensors = dataclasses.replace(
        base.sensors,
        gyro_noise=row["sensors_gyro_noise"],
        gyro_bias=row["sensors_gyro_bias"],
        acc_noise=row["sensors_acc_noise"],
    )
    pilot = dataclasses.replace(base.pilot, t_land=duration + 100.0)
    return base.replace(duration=duration, hand=hand, sensors=sensors, pilot=pilot)


def _airframe(base: Airframe, row: pd.Series) -> Airframe:
    return dataclasses.replace(
        base,
        mass=base.mass * row["scale_mass"],
        inertia=tuple(j * row["scale_inertia"] for j in base.inertia),  # type: ignore[arg-type]
        k_f=base.k_f * row["scale_k_f"],
        f_max=base.f_max * row["scale_k_f"],
    )


def outcome_columns(vectors: np.ndarray) -> dict[str, Any]:
    """Outcome vectors ``(N, N_OUT)`` as table columns."""
    v = vectors
    ff = v[:, O.O_FF_END] - v[:, O.O_FF_START]
    launched = np.isfinite(v[:, O.O_T_LAUNCH])
    recovered, crashed, diverged = (v[:, i] > 0 for i in (O.O_RECOVERED, O.O_CRASHED, O.O_DIVERGED))
    return {
        "outcome": O.classify(recovered, crashed, diverged, launched),
        "launched": launched,
        "recovered": recovered,
        "time_to_recover": v[:, O.O_T_RECOVERY],
        "altitude_lost": v[:, O.O_ALT_LOST],
        "min_height": v[:, O.O_MIN_HEIGHT],
        "crashed": crashed,
        "impact_speed": v[:, O.O_IMPACT_SPEED],
        "settled_error": v[:, O.O_SETTLED_ERR],
        "diverged": diverged,
        "reason": [O.REASONS[int(r)] for r in v[:, O.O_REASON]],
        "free_fall_duration": ff,
        "t_release": v[:, O.O_T_RELEASE],
        "t_contact": v[:, O.O_T_CONTACT],
        "landed": v[:, O.O_LANDED] > 0,
        "max_rate": v[:, O.O_MAX_RATE],
    }


def run_chunk(spec: SweepSpec, k: int) -> pd.DataFrame:
    """Fly every throw of chunk ``k`` with every contender; one row per (throw, contender)."""
    from plant.builtin import load_scenario
    from plant.params import pack_airframe
    from plant.rng import vehicle_seeds
    from sim.kernel import run_batch

    _maybe_die(k)
    draws = draw_chunk(spec, k)
    base = load_scenario(spec.scenario)
    seeds = vehicle_seeds(spec.seed, [int(i) for i in draws["throw"]])
    frames = []
    for contender in spec.contenders:
        params = contender.params
        P, PP, SC = [], [], []
        for _, row in draws.iterrows():
            airframe = _airframe(params.airframe, row)
            scenario = _scenario(base, row, spec.duration)
            P.append(params.replace(airframe=airframe).pack())
            PP.append(pack_airframe(airframe))
            SC.append(scenario.pack(airframe))
        out = np.full((len(draws), O.N_OUT), np.nan)
        run_batch(np.stack(P), np.stack(PP), np.stack(SC), seeds, out)
        frame = draws.copy()
        frame.insert(1, "contender", contender.label)
        for name, col in outcome_columns(out).items():
            frame[name] = col
        frames.append(frame)
    table = pd.concat(frames, ignore_index=True)
    table["throw"] = table["throw"].astype(np.int64)
    return table
