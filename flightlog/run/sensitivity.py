"""How a throw's outcome depends on the hardware: rotor lag, ESC start-up, actuator scaling.

The paper's two tests are flown on a modelled AR.Drone 2.0 whose rotor lag is
calibrated (15 ms; published about 30 ms, :func:`controller.params.ardrone2`) and
whose ESC start-up (1.0 s) is fitted to Fig. 6.  :func:`hardware_sensitivity`
flies the same throw (same seed, same noise) again with each of those three
inputs moved over its plausible range, the published values included, and
:func:`stops_recovering` says where, on either side of the value in force, the
throw stops being recovered.  ``flightlog simulate`` prints it for the paper's
scenarios and their reports show it.

The torque scaling multiplies the law's torque units (``fl-air``: 4 l f_max N m
per unit for roll and pitch) and leaves thrust alone: it moves the attitude loop's
gain, which is what the rotor lag interacts with.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from controller import ControllerParams, Trace
from controller.params import ActuatorScaling
from plant.scenario import Scenario
from sim import simulate

LAGS = (0.005, 0.01, 0.0125, 0.015, 0.0175, 0.02, 0.025, 0.03, 0.035, 0.04)
"""[s] rotor time constants tried: 30 ms is the published AR.Drone 2.0 motor (Li 2014;
paparazzi's ardrone2 INDI airframe, 0.06 per 1/512 s step = 31.6 ms)."""

ESC_STARTUPS = (0.05, 0.2, 0.5, 0.75, 0.9, 1.0, 1.1, 1.25, 1.5)
"""[s] ESC start-ups tried: 0.05-0.2 s for DShot/BLHeli ESCs (SPEC section 3), 1.0 s the
fit to the paper's AR.Drone."""

TORQUE_FACTORS = (0.5, 0.7, 0.8, 0.9, 1.0, 1.1, 1.25, 1.5, 2.0)
"""Multiples of the torque scaling in force."""


@dataclass(frozen=True, slots=True)
class Trial:
    """One re-flown throw: which input, its value, and what came of it.

    ``recovery_after_ff`` is the time from the end of the free fall to gamma_R >= 0.5 [s].
    """

    quantity: str
    value: float
    unit: str
    nominal: bool
    recovered: bool
    crashed: bool
    recovery_after_ff: float | None


def _with_airframe(p: ControllerParams, **changes: Any) -> ControllerParams:
    return p.replace(airframe=dataclasses.replace(p.airframe, **changes))


def _with_torque(p: ControllerParams, factor: float) -> ControllerParams:
    s = p.actuator_scaling
    torque = (s.torque[0] * factor, s.torque[1] * factor, s.torque[2] * factor)
    name = s.name if factor == 1.0 else f"{s.name} x{factor:g} torque"
    return p.replace(scaling=ActuatorScaling(name=name, torque=torque, thrust=s.thrust))


def _cases(p: ControllerParams) -> list[tuple[str, float, str, bool, ControllerParams]]:
    a = p.airframe
    out = [("rotor lag", v, "s", v == a.tau_motor, _with_airframe(p, tau_motor=v)) for v in LAGS]
    out += [
        ("ESC start-up", v, "s", v == a.esc_startup, _with_airframe(p, esc_startup=v))
        for v in ESC_STARTUPS
    ]
    out += [("torque scaling", f, "x", f == 1.0, _with_torque(p, f)) for f in TORQUE_FACTORS]
    return out


def hardware_sensitivity(
    scenario: Scenario, params: ControllerParams | None = None, seed: int = 0
) -> list[Trial]:
    """The throw re-flown over :data:`LAGS`, :data:`ESC_STARTUPS` and :data:`TORQUE_FACTORS`."""
    p = params if params is not None else ControllerParams()
    trials = []
    for quantity, value, unit, nominal, pv in _cases(p):
        r = simulate(scenario, pv, seed=seed)
        o = r.outcome
        ff_end = o.free_fall[1]
        after = None
        if o.recovered and o.t_handover is not None and ff_end is not None:
            after = o.t_handover - ff_end
        trials.append(Trial(quantity, value, unit, nominal, o.recovered and not o.crashed,
                            o.crashed, after))  # fmt: skip
    return trials


def stops_recovering(trials: Sequence[Trial], quantity: str) -> tuple[float | None, float | None]:
    """The nearest values below and above the one in force at which the throw is not
    recovered (None: recovered over the whole range on that side)."""
    mine = sorted((t for t in trials if t.quantity == quantity), key=lambda t: t.value)
    k = next((i for i, t in enumerate(mine) if t.nominal), None)
    if k is None:
        return None, None
    below = next((t.value for t in reversed(mine[:k]) if not t.recovered), None)
    above = next((t.value for t in mine[k + 1 :] if not t.recovered), None)
    return below, above


def of_trace(trace: Trace) -> list[Trial] | None:
    """:func:`hardware_sensitivity` of the closed-loop run ``trace`` came from (its metadata
    names the scenario, parameters and seed); None for any other Trace."""
    md: dict[str, Any] = trace.metadata
    if md.get("mode") != "closed-loop" or not md.get("scenario") or not md.get("params"):
        return None
    scenario = Scenario.from_mapping(md["scenario"])
    params = ControllerParams.from_mapping(md["params"])
    return hardware_sensitivity(scenario, params, seed=int(md.get("seed", 0)))


def _value(t: Trial) -> str:
    return f"{1000 * t.value:g} ms" if t.unit == "s" and t.value < 0.1 else f"{t.value:g} {t.unit}"


def _bound(like: Trial, v: float | None) -> str:
    return "none" if v is None else _value(dataclasses.replace(like, value=v))


def summary_lines(trials: Sequence[Trial]) -> list[str]:
    """One line per input: each value's outcome, then where the throw stops recovering."""
    lines = []
    for quantity in dict.fromkeys(t.quantity for t in trials):
        mine = [t for t in trials if t.quantity == quantity]
        cells = []
        for t in mine:
            got = "crash" if t.crashed else ("lost" if not t.recovered else
                                              f"{t.recovery_after_ff:.2f} s")  # fmt: skip
            cells.append(f"{_value(t)}{'*' if t.nominal else ''}: {got}")
        lo, hi = stops_recovering(trials, quantity)
        lo_s, hi_s = (_bound(mine[0], v) for v in (lo, hi))
        lines.append(f"{quantity}: " + ", ".join(cells))
        lines.append(f"  nearest value not recovered: below {lo_s}, above {hi_s}")
    return lines


__all__ = [
    "ESC_STARTUPS",
    "LAGS",
    "TORQUE_FACTORS",
    "Trial",
    "hardware_sensitivity",
    "of_trace",
    "stops_recovering",
    "summary_lines",
]
