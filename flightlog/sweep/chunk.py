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
* the timeline is compressed for sweeps: grab at 0.2 s, lift ``lift`` seconds
  (0.5 by default), push 0.1 s after, and the run lasts ``duration`` seconds in
  all; the pilot does not land within it.  A throw-mode contender watches its
  velocity in the hand: a quick lift to a high hold point is itself a fast
  motion (0.5 s to 3 m peaks near 9 m/s and clips a 4 g accelerometer), so a
  shoot-out lifts slowly (``lift = 2``).  Whatever ``lift`` says, a hold point is
  lifted slowly enough that the lift's peak acceleration (min-jerk: 5.77 h / T^2)
  stays below :data:`LIFT_ACC`, so the paper's controller does not take the lift
  for a launch either (a 2 m lift in 0.5 s reads 5 g and latched gamma_mu in the
  hand, starting the motors before the throw); the push and the run's end then
  move later by the extra lift time;
* the airframe's mass, inertia and thrust coefficient are scaled by the drawn
  factors; ``f_max`` scales with ``k_f`` (same rotor speed limit);
* the ESCs' start-up and the rotors' time constant (``esc_startup``, ``tau_motor`` [s]) are
  the drawn values of ``[airframe] esc_startup`` / ``tau_motor`` for every contender of a
  throw (the same hardware), else the base scenario's ``[airframe]``, else each contender's
  airframe's; the columns say which value each row flew;
* ``recoverable`` is :func:`plant.bound.recoverable` of the row's release, hardware and
  run length for the contender's ``bound_class`` (:func:`bound_class`): whether any
  controller could have avoided a crash, from physics alone;
* a throw-mode contender (:mod:`sim.contenders`) gets GPS fixes on the throws
  whose drawn ``gps`` is 1 (``[gps] fraction``); the paper's controller uses none;
* ``release_tilt`` is the angle [deg] between the body z axis and up at the
  release (the hand's pose then, spin-up included), ``release_speed`` the speed
  then [m/s], and ``attitude_class`` puts
  it in one of :data:`ATTITUDE_CLASSES`: upright below 60 deg, inverted above
  120 deg, sideways between.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, cast

import numpy as np
import pandas as pd

from controller import Airframe
from flightlog.sweep.spec import ABSOLUTE_KEYS, Contender, SweepSpec, draw_chunk, throw_scenario
from sim import outcome as O
from sim.contenders import applicable, paper_vector

ATTITUDE_CLASSES = ("upright", "sideways", "inverted")
"""Release attitude classes by tilt: below 60 deg, 60-120 deg, above 120 deg."""

FAULT_ENV = "FLIGHTLOG_SWEEP_KILL_CHUNK"
"""Test hook: ``"K:MARKER"`` makes the worker running chunk ``K`` die (``os._exit``)
the first time, creating file ``MARKER`` so the rerun succeeds.  Used by the
test that a dead worker costs only its chunk."""

OUTCOME_COLUMNS = (
    "outcome",
    "applicable",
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
(:func:`sim.outcome.classify` of ``launched``, ``recovered``, ``crashed``, ``diverged`` and
``applicable``: whether the strategy can fly the throw at all,
:func:`sim.contenders.applicable`)."""


def _maybe_die(k: int) -> None:
    spec = os.environ.get(FAULT_ENV)
    if not spec:
        return
    chunk, _, marker = spec.partition(":")
    if int(chunk) == k and not os.path.exists(marker):
        with open(marker, "w") as fh:
            fh.write("killed once\n")
        os._exit(17)


def _airframe(base: Airframe, row: dict[str, Any]) -> Airframe:
    def drawn(key: str, own: float) -> float:
        v = float(row.get(key, math.nan))
        return own if math.isnan(v) else v

    assert set(ABSOLUTE_KEYS) == {"esc_startup", "tau_motor"}
    return dataclasses.replace(
        base,
        mass=base.mass * row["scale_mass"],
        inertia=tuple(j * row["scale_inertia"] for j in base.inertia),  # type: ignore[arg-type]
        k_f=base.k_f * row["scale_k_f"],
        f_max=base.f_max * row["scale_k_f"],
        esc_startup=drawn("esc_startup", base.esc_startup),
        tau_motor=drawn("tau_motor", base.tau_motor),
    )


def bound_class(contender: Contender) -> str:
    """Which :data:`plant.bound.CLASSES` entry bounds ``contender``: ``"idle"`` for a throw
    mode whose motors spin while it waits (``THROW_MOT_START = 1``), ``"launch"`` otherwise
    (the paper's controller enables them at its launch detection, the others later)."""
    s = contender.strategy
    return "idle" if s is not None and getattr(s, "THROW_MOT_START", 0) == 1 else "launch"


def release_bound(sc: np.ndarray, airframe: Airframe, klass: str, crash_speed: float) -> bool:
    """:func:`plant.bound.recoverable` of packed scenario ``sc`` flown with ``airframe``,
    for a strategy of class ``klass``: the ESC start-up counts from the push's start, or a
    knock's in the hand if the scenario has one (``launch``), or was paid in the hand
    (``idle``)."""
    from plant import layout as X
    from plant.bound import recoverable
    from plant.hand import H_P, H_Q, H_V, H_W, N_H, hand_state, release_time

    t_rel = release_time(sc)
    hs = np.zeros(N_H)
    hand_state(sc, t_rel, hs)
    t_enable = sc[X.SC_T_PUSH]  # no launch can be detected before the push ...
    if sc[X.SC_JOLT_ACC] > 0.0:  # ... unless a knock in the hand comes first
        t_enable = min(t_enable, sc[X.SC_JOLT_T])
    t_on = -1e3 if klass == "idle" else t_enable + airframe.esc_startup - t_rel
    ok, _ = recoverable(
        airframe, hs[H_P + 2], tuple(hs[H_V : H_V + 3]), tuple(hs[H_Q : H_Q + 4]),
        tuple(hs[H_W : H_W + 3]), t_on, sc[X.SC_DURATION] - t_rel, crash_speed,
    )  # fmt: skip
    return ok


def outcome_columns(vectors: np.ndarray, flyable: Any = True) -> dict[str, Any]:
    """Outcome vectors ``(N, N_OUT)`` as table columns; ``flyable``: whether the strategy
    can fly each throw at all (:func:`sim.contenders.applicable`), per row or one bool."""
    v = vectors
    ff = v[:, O.O_FF_END] - v[:, O.O_FF_START]
    launched = np.isfinite(v[:, O.O_T_LAUNCH])
    recovered, crashed, diverged = (v[:, i] > 0 for i in (O.O_RECOVERED, O.O_CRASHED, O.O_DIVERGED))
    ap = np.broadcast_to(np.asarray(flyable, dtype=bool), launched.shape).copy()
    return {
        "outcome": O.classify(recovered, crashed, diverged, launched, ap),
        "applicable": ap,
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


def release_state(sc: np.ndarray) -> tuple[float, float]:
    """Tilt [deg] of the body z axis from up, and speed [m/s], at the release of packed ``sc``."""
    from controller.quaternion import rotate
    from plant.hand import H_Q, H_V, N_H, hand_state, release_time

    hs = np.zeros(N_H)
    hand_state(sc, release_time(sc), hs)
    q = (hs[H_Q], hs[H_Q + 1], hs[H_Q + 2], hs[H_Q + 3])
    cos_t = rotate(q, (0.0, 0.0, 1.0))[2]
    speed = float(np.linalg.norm(hs[H_V : H_V + 3]))
    return math.degrees(math.acos(min(max(cos_t, -1.0), 1.0))), speed


def attitude_class(tilt_deg: np.ndarray | pd.Series) -> np.ndarray:
    """:data:`ATTITUDE_CLASSES` entry of each release tilt [deg]."""
    t = np.asarray(tilt_deg, dtype=np.float64)
    return np.select([t < 60.0, t > 120.0], ["upright", "inverted"], default="sideways")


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
    # plain dicts, not ``iterrows`` Series: the same float64 values, and a chunk of 250
    # spent ~0.3 s of its ~1 s Python set-up in Series indexing (cProfile, issue 16)
    rows = cast(list[dict[str, Any]], draws.to_dict("records"))
    SC0 = [throw_scenario(base, row, spec.duration, spec.lift) for row in rows]
    packed = []
    for contender in spec.contenders:
        params = contender.params
        P, PP, SC, CP = [], [], [], []
        for row, scenario in zip(rows, SC0, strict=True):
            airframe = _airframe(base.airframe.apply(params.airframe), row)
            P.append(params.replace(airframe=airframe).pack())
            PP.append(pack_airframe(airframe))
            SC.append(scenario.pack(airframe))
            if contender.strategy is None:
                CP.append(paper_vector())
            else:
                CP.append(contender.strategy.pack(bool(row["gps"]), spec.gps))
        packed.append((P, PP, SC, CP))
    # the hand's entries of a packed scenario do not depend on the airframe (only the
    # sensor and controller steps do): the release state is read from the first
    # contender's vectors instead of packing every scenario once more (a fifth of a
    # chunk's Python set-up, issue 16)
    rel = [release_state(sc) for sc in packed[0][2]] if packed else [
        release_state(s.pack(Airframe())) for s in SC0]  # fmt: skip
    draws["release_tilt"] = [r[0] for r in rel]
    draws["release_speed"] = [r[1] for r in rel]
    draws["attitude_class"] = attitude_class(draws["release_tilt"])
    draws["gps"] = draws["gps"] > 0.5
    crash = base.ground.crash_speed
    for contender, (P, PP, SC, CP) in zip(spec.contenders, packed, strict=True):
        out = np.full((len(draws), O.N_OUT), np.nan)
        run_batch(np.stack(P), np.stack(PP), np.stack(SC), seeds, out, np.stack(CP))
        frame = draws.copy()
        frame.insert(1, "contender", contender.label)
        frame.insert(
            2, "strategy", "paper" if contender.strategy is None else contender.strategy.name
        )
        airframes = [_airframe(base.airframe.apply(contender.params.airframe), row)
                     for row in rows]  # fmt: skip
        frame["esc_startup"] = [a.esc_startup for a in airframes]  # drawn, or the contender's
        frame["tau_motor"] = [a.tau_motor for a in airframes]
        klass = bound_class(contender)
        frame["bound_class"] = klass
        frame["recoverable"] = [
            release_bound(sc, a, klass, crash) for sc, a in zip(SC, airframes, strict=True)
        ]
        ok = [applicable(cp) for cp in CP]
        for name, col in outcome_columns(out, ok).items():
            frame[name] = col
        frames.append(frame)
    table = pd.concat(frames, ignore_index=True)
    table["throw"] = table["throw"].astype(np.int64)
    return table


def fly_throw(spec: SweepSpec, index: int) -> list[tuple[str, Any]]:
    """Throw ``index`` of ``spec`` flown by every contender, recording every tick.

    The same scenario, airframe, noise stream and GPS setting as the sweep's row,
    so each outcome equals the table's: ``(label, sim.SimResult)`` per contender.
    """
    from plant.builtin import load_scenario
    from sim.runner import _metadata, _result, run_contender

    if not 0 <= index < spec.throws:
        from controller.errors import ParameterError

        raise ParameterError("--replay", f"throw {index} is not in 0..{spec.throws - 1}")
    from flightlog.sweep.spec import draw_throw

    row = draw_throw(spec, index)
    scenario = throw_scenario(load_scenario(spec.scenario), row, spec.duration, spec.lift)
    out = []
    base = load_scenario(spec.scenario)
    for c in spec.contenders:
        airframe = _airframe(base.airframe.apply(c.params.airframe), row)
        params = c.params.replace(airframe=airframe)
        gps = bool(row["gps"] > 0.5)
        cp = None if c.strategy is None else c.strategy.pack(gps, spec.gps)
        rows, rec, crec, o = run_contender(params, airframe, scenario.pack(airframe), spec.seed,
                                           cp=cp, index=index)  # fmt: skip
        res = _result(rows, rec, o, _metadata(scenario, params, spec.seed, airframe), scenario,
                      params, spec.seed, airframe)  # fmt: skip
        if c.strategy is not None:
            res.contender, res.gps, res.nav = c.strategy, gps, crec
            if cp is not None and not applicable(cp):
                res.outcome = dataclasses.replace(res.outcome, applicable=False)
        out.append((c.label, res))
    return out
