"""The error and warning roots shared by every flightlog package.

They live here, in the dependency-free numerics package, so that ``controller``
and ``plant`` can raise them without importing ``flightlog``; ``flightlog.errors``
re-exports them and adds the I/O errors.  The CLI turns any
:class:`FlightlogError` into one line on stderr and a non-zero exit.
"""

from __future__ import annotations


class FlightlogError(Exception):
    """Root of every error a user can cause with a bad file, parameter or input."""


class FlightlogWarning(UserWarning):
    """Something was repaired or looks suspicious; the result is still usable."""


class ParameterError(FlightlogError):
    """A parameter (TOML key, dataclass field) is unknown or has a bad value."""

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = reason
        super().__init__(f"parameter {key!r}: {reason}")


class InputError(FlightlogError):
    """A sample fed to the controller is unusable (NaN, time going backwards, ...)."""

    def __init__(self, field: str, index: int | None, reason: str) -> None:
        self.field = field
        self.index = index
        self.reason = reason
        where = f" at sample {index}" if index is not None else ""
        super().__init__(f"input {field!r}{where}: {reason}")
