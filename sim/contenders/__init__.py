"""Throw-mode contenders: ArduPilot's Throw mode and PX4's throw launch, on the same plant.

Pure numerics (imports :mod:`controller` and :mod:`plant` only).  Each contender
is a compiled tick (:func:`sim.contenders.tick.contender_tick`) that the closed
loop (:mod:`sim.kernel`) runs in place of the paper's controller when the
vehicle's contender vector says so, with the same airframe, motors, ESC
start-up, sensor noise and ground: what differs is the strategy alone.

Modules: :mod:`.params` (the parameters, under the projects' names),
:mod:`.layout` (flat-array indices, stages), :mod:`.estimator` (navigation and
the GPS receiver), :mod:`.control` (the cascaded loops and their tuning),
:mod:`.ardupilot`, :mod:`.px4` (the throw logic), :mod:`.tick`.
"""

from sim.contenders.layout import CREC_COLUMNS
from sim.contenders.params import (
    STRATEGIES,
    ArduPilotThrow,
    Cascade,
    Gps,
    Px4Throw,
    Strategy,
    applicable,
    paper_vector,
    strategy_from,
    strategy_mapping,
)

STAGE_NAMES = {
    "ardupilot-throw": {
        1: "Throw_Detecting",
        2: "Throw_Wait_Throttle_Unlimited",
        3: "Throw_Uprighting",
        4: "Throw_HgtStabilise",
        5: "Throw_PosHold",
        6: "Land",
        7: "Landed",
    },
    "px4-throw": {
        1: "ARMED (waiting for throw)",
        2: "UNSAFE (throw detected, waiting to fall)",
        3: "FLYING (stabilising)",
        5: "FLYING (holding)",
        6: "Land",
        7: "Landed",
    },
}
"""Stage code (:mod:`sim.contenders.layout` ``ST_*``) -> the project's own stage name."""

__all__ = [
    "CREC_COLUMNS",
    "STAGE_NAMES",
    "STRATEGIES",
    "ArduPilotThrow",
    "Cascade",
    "Gps",
    "Px4Throw",
    "Strategy",
    "applicable",
    "paper_vector",
    "strategy_from",
    "strategy_mapping",
]
