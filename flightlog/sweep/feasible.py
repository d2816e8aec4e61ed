"""Whether a sweep can finish: its wall time at the measured rate, and its table's memory.

Checked before anything is written (:func:`flightlog.sweep.runner.run_sweep`
calls :func:`check_feasible` first): a sweep longer than :data:`MAX_HOURS` at
:data:`SIM_RATE` on the workers it will have, or whose results table would
take more than half this machine's memory, is refused with the estimate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from controller.errors import ParameterError
from flightlog.sweep.spec import SweepSpec

SIM_RATE = 800.0
"""[simulated vehicle-seconds per wall-clock second] one sweep worker flies.

Measured on the 2-core development machine: the shipped ``envelope.toml`` (2000
throws x 2 contenders x 5 s) in about 12 s on 2 workers gives 830; one chunk of
250 throws x 2 under a load of 8 gave 540.  Estimates are rough, and say so."""

MAX_HOURS = 168.0
"""[h] longest sweep accepted (a week at :data:`SIM_RATE`)."""

ROW_BYTES = 1000
"""[B] memory per result row while the table is assembled (about 270 in the frame, x3)."""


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
