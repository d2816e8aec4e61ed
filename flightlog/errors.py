"""Errors of the I/O layer; the roots are shared with the numerics packages."""

from __future__ import annotations

from pathlib import Path

from controller.errors import FlightlogError, FlightlogWarning, InputError, ParameterError

__all__ = [
    "FlightlogError",
    "FlightlogWarning",
    "InputError",
    "InputFileError",
    "LogFormatError",
    "MissingStreamError",
    "OutputError",
    "ParameterError",
]


class LogFormatError(FlightlogError):
    """A file could not be read as a flight log (unknown, damaged or unsupported)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class MissingStreamError(FlightlogError):
    """A stream (role) the caller needs is not in the log, or a named topic is absent."""

    def __init__(self, path: str | Path, role: str, reason: str) -> None:
        self.path = str(path)
        self.role = role
        self.reason = reason
        super().__init__(f"{self.path}: {role}: {reason}")


class OutputError(FlightlogError):
    """An output path is unusable (would overwrite an input, non-empty directory, ...)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")


class InputFileError(FlightlogError):
    """An input file cannot be read: missing, not a regular file, unreadable, not UTF-8, ..."""

    def __init__(self, path: str | Path, what: str, reason: str) -> None:
        self.path = str(path)
        self.what = what
        self.reason = reason
        super().__init__(f"{self.path} ({what}): {reason}")
