"""Whether a sweep can run and finish, checked before any work.

:func:`check_throws` (from :func:`flightlog.sweep.load.load_spec`): the scenario
exists (:func:`scenario_source`) and the throws at the corners of the ranges are
valid scenarios, built as a worker builds them.  :func:`check_feasible` (from
:func:`flightlog.sweep.runner.run_sweep`, before anything is written): a sweep
longer than :data:`MAX_HOURS` at :data:`SIM_RATE` on the workers it will have, or
whose results table would take more than half this machine's memory, is refused
with the estimate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from controller.errors import ParameterError
from flightlog.sweep.spec import SweepSpec, draw_throw, throw_scenario

SCENARIO_KEYS = {
    "duration": "duration",
    "hand.release_height": "release.height",
    "hand.push_duration": "push.duration",
    "hand.push_acc": "push.acceleration",
    "hand.push_direction": "push.elevation",
    "hand.t_lift": "lift",
    "hand.t_push": "lift",
}
"""A scenario parameter a drawn throw sets -> the sweep key that sets it."""

SIM_RATE = 800.0
"""[simulated vehicle-seconds per wall-clock second] one sweep worker flies.

Measured on the 2-core development machine: the shipped ``envelope.toml`` (2000
throws x 2 contenders x 5 s) in about 12 s on 2 workers gives 830; one chunk of
250 throws x 2 under a load of 8 gave 540.  Estimates are rough, and say so."""

MAX_HOURS = 168.0
"""[h] longest sweep accepted (a week at :data:`SIM_RATE`)."""

ROW_BYTES = 1000
"""[B] memory per result row while the table is assembled (about 270 in the frame, x3)."""


def scenario_source(name: str, base: Path) -> str:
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
    from plant.builtin import load_scenario

    base = load_scenario(spec.scenario)
    for words, row in _corners(spec):
        try:
            throw_scenario(base, dict(row), spec.duration, spec.lift)
        except ParameterError as err:
            key = SCENARIO_KEYS.get(err.key, f"scenario ({err.key})")
            reason = f"the throw drawn at {words} is invalid: {err.reason}"
            raise ParameterError(key, reason) from None


@dataclass(frozen=True)
class Estimate:
    """How long a sweep would take, and how much memory its table needs."""

    seconds: float
    workers: int | None
    table_bytes: int

    def text(self) -> str:
        """``about 3.2 h on 2 workers``."""
        s = self.seconds
        span = f"{s:.0f} s" if s < 120 else f"{s / 60:.0f} min" if s < 7200 else f"{s / 3600:.1f} h"
        return f"about {span} on {self.workers} worker(s) at {SIM_RATE:g} simulated s/s each"


def estimate(spec: SweepSpec, workers: int | None) -> Estimate:
    """The wall time at :data:`SIM_RATE` on ``workers`` (None: unknown, a remote cluster)."""
    vehicle_seconds = spec.throws * len(spec.contenders) * spec.duration
    n = workers if workers else None
    seconds = vehicle_seconds / (SIM_RATE * (n or 1))
    return Estimate(seconds, n, spec.throws * len(spec.contenders) * ROW_BYTES)


def check_feasible(spec: SweepSpec, workers: int | None) -> Estimate:
    """Refuse a sweep that could not finish (see the module docstring); its estimate.

    ``workers``: the processes that will fly it (None: unknown, a remote cluster, for
    which only the memory of the table is checked).
    """
    try:
        return _feasible(spec, workers)
    except ParameterError as err:
        where = f"{spec.source_path}: " if spec.source_path else ""
        raise ParameterError(f"{where}{err.key}", err.reason) from None


def _feasible(spec: SweepSpec, workers: int | None) -> Estimate:
    est = estimate(spec, workers)
    total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    if est.table_bytes > total // 2:
        raise ParameterError(
            "throws",
            f"{spec.throws} throws x {len(spec.contenders)} contender(s) make a results table "
            f"of about {est.table_bytes / 1e9:.3g} GB, more than half this machine's "
            f"{total / 1e9:.3g} GB of memory",
        )
    if workers and est.seconds > MAX_HOURS * 3600:
        raise ParameterError(
            "throws",
            f"{spec.throws} throws x {len(spec.contenders)} contender(s) x {spec.duration:g} s "
            f"would take {est.text()}; at most {MAX_HOURS:g} h is accepted (fewer throws, a "
            "shorter duration or more workers)",
        )
    return est
