"""Closed-loop simulation: the plant (:mod:`plant`) flown by the deployment controller.

:func:`simulate` runs one throw and records everything (a Trace, the plant's
truth, the :class:`Outcome`); :func:`simulate_batch` runs many in parallel and
returns only their outcomes (sweeps); :func:`simulate_log` seeds a simulation
from a recorded throw; :func:`result_to_log` turns a result into a
:class:`~flightlog.types.FlightLog` that replays like a recorded flight.
"""

from flightlog.sim.outcome import Outcome
from flightlog.sim.runner import PLANT_COLUMNS, SimResult, outcomes, simulate, simulate_batch
from flightlog.sim.seeded import simulate_log
from flightlog.sim.to_log import result_to_log

__all__ = [
    "PLANT_COLUMNS",
    "Outcome",
    "SimResult",
    "outcomes",
    "result_to_log",
    "simulate",
    "simulate_batch",
    "simulate_log",
]
