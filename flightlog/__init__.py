"""flightlog: data, I/O, replay and reports around the deployment controller."""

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
