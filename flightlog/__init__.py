"""flightlog: data, I/O, replay and reports around the deployment controller.

The names are imported on first use (:mod:`controller.lazy_exports`): importing
``flightlog.errors`` or ``flightlog.claims`` alone does not load pandas or numba.
"""

from typing import TYPE_CHECKING

from controller.lazy_exports import install

if TYPE_CHECKING:
    from flightlog.align import Alignment, align, controller_inputs
    from flightlog.errors import FlightlogError, LogFormatError, MissingStreamError
    from flightlog.importers import ImportOptions, open_log
    from flightlog.replay import ReplayResult, replay, replay_log
    from flightlog.trace_io import read_trace, write_trace
    from flightlog.types import FlightLog, LogMetadata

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
        "Alignment": "flightlog.align",
        "FlightLog": "flightlog.types",
        "FlightlogError": "flightlog.errors",
        "ImportOptions": "flightlog.importers",
        "LogFormatError": "flightlog.errors",
        "LogMetadata": "flightlog.types",
        "MissingStreamError": "flightlog.errors",
        "ReplayResult": "flightlog.replay",
        "align": "flightlog.align",
        "controller_inputs": "flightlog.align",
        "open_log": "flightlog.importers",
        "read_trace": "flightlog.trace_io",
        "replay": "flightlog.replay",
        "replay_log": "flightlog.replay",
        "write_trace": "flightlog.trace_io",
    },
)
