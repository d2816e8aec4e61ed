"""Closed-loop simulation: the plant (:mod:`plant`) flown by the deployment controller.

Pure numerics: imports :mod:`controller` and :mod:`plant` only, never
``flightlog`` or ``cli``.  :func:`simulate` runs one throw and records
everything (a Trace, the plant's truth, the :class:`Outcome`);
:func:`simulate_batch` runs many in parallel and returns only their outcomes
(sweeps).  What joins a simulation to logs lives in ``flightlog``:
:func:`flightlog.run.seeded.simulate_log` seeds a simulation from a recorded throw
and :func:`flightlog.run.to_log.result_to_log` turns a result into a FlightLog.
"""

from sim.outcome import Outcome
from sim.runner import PLANT_COLUMNS, SimResult, outcomes, simulate, simulate_batch

__all__ = [
    "PLANT_COLUMNS",
    "Outcome",
    "SimResult",
    "outcomes",
    "simulate",
    "simulate_batch",
]
