"""The paper's deployment controller (Abaunza & Castillo), pure numerics.

Imports nothing from ``flightlog`` or ``cli``.  Public API::

    from controller import DeploymentController, ControllerInputs, ControllerParams
    trace = DeploymentController(ControllerParams()).run(inputs)  # the default variant

The names are imported on first use (:mod:`controller.lazy_exports`): importing
``controller.errors`` alone does not load numba.
"""

from typing import TYPE_CHECKING

from controller.lazy_exports import install

if TYPE_CHECKING:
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

install(
    __name__,
    {
        "ActuatorScaling": "controller.params",
        "Airframe": "controller.params",
        "Anomaly": "controller.events",
        "COLUMN_UNITS": "controller.layout",
        "ControllerInputs": "controller.core",
        "ControllerParams": "controller.params",
        "DeploymentController": "controller.core",
        "Events": "controller.events",
        "FlightlogError": "controller.errors",
        "FlightlogWarning": "controller.errors",
        "Gains": "controller.params",
        "GroundContact": "controller.events",
        "InputError": "controller.errors",
        "MIN_FREE_FALL": "controller.events",
        "ParameterError": "controller.errors",
        "Recovery": "controller.params",
        "StepOutput": "controller.core",
        "TRACE_COLUMNS": "controller.layout",
        "Trace": "controller.trace",
        "VARIANTS": "controller.params",
        "airframe_preset": "controller.params",
        "ardrone2": "controller.params",
        "run": "controller.core",
    },
)
