"""flightlog: data, I/O, replay and reports around the deployment controller.

The names are imported on first use (:mod:`controller.lazy_exports`): importing
``flightlog.errors`` or ``flightlog.claims`` alone does not load pandas or numba.
"""

from typing import TYPE_CHECKING

from controller.lazy_exports import install

if TYPE_CHECKING:
    from flightlog.errors import FlightlogError, LogFormatError, MissingStreamError
    from flightlog.importers import ImportOptions, open_log
    from flightlog.log.align import Alignment, align, controller_inputs
    from flightlog.log.types import FlightLog, LogMetadata
    from flightlog.run.replay import ReplayResult, replay, replay_log
    from flightlog.run.trace_io import read_trace, write_trace

__all__ = [
    "Alignment",
    "FlightLog",
    "FlightlogError",
    "ImportOptions",
    "LogFormatError",
    "LogMetadata",
    "MissingStreamError",
    "ReplayResult",
    "align",
    "controller_inputs",
    "open_log",
    "read_trace",
    "replay",
    "replay_log",
    "write_trace",
]

install(
    __name__,
    {
        "Alignment": "flightlog.log.align",
        "FlightLog": "flightlog.log.types",
        "FlightlogError": "flightlog.errors",
        "ImportOptions": "flightlog.importers",
        "LogFormatError": "flightlog.errors",
        "LogMetadata": "flightlog.log.types",
        "MissingStreamError": "flightlog.errors",
        "ReplayResult": "flightlog.run.replay",
        "align": "flightlog.log.align",
        "controller_inputs": "flightlog.log.align",
        "open_log": "flightlog.importers",
        "read_trace": "flightlog.run.trace_io",
        "replay": "flightlog.run.replay",
        "replay_log": "flightlog.run.replay",
        "write_trace": "flightlog.run.trace_io",
    },
)
