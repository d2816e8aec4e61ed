"""The paper's deployment controller (Abaunza & Castillo), pure numerics.

Imports nothing from ``flightlog`` or ``cli``.  Public API::

    from controller import DeploymentController, ControllerInputs, ControllerParams
    trace = DeploymentController(ControllerParams()).run(inputs)  # the default variant
"""

from controller.core import ControllerInputs, DeploymentController, StepOutput, run
from controller.errors import FlightlogError, FlightlogWarning, InputError, ParameterError
from controller.events import MIN_FREE_FALL, Anomaly, Events, GroundContact
from controller.layout import COLUMN_UNITS, TRACE_COLUMNS
from controller.params import (
    VARIANTS,
    ActuatorScaling,
    Airframe,
    ControllerParams,
    Gains,
    Recovery,
    airframe_preset,
    ardrone2,
)
from controller.trace import Trace

__all__ = [
    "COLUMN_UNITS",
    "MIN_FREE_FALL",
    "TRACE_COLUMNS",
    "VARIANTS",
    "ActuatorScaling",
    "Airframe",
    "Anomaly",
    "ControllerInputs",
    "ControllerParams",
    "DeploymentController",
    "Events",
    "FlightlogError",
    "FlightlogWarning",
    "Gains",
    "GroundContact",
    "InputError",
    "ParameterError",
    "Recovery",
    "StepOutput",
    "Trace",
    "airframe_preset",
    "ardrone2",
    "run",
]
