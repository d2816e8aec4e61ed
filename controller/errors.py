"""The error and warning roots shared by every flightlog package.

They live here, in the dependency-free numerics package, so that ``controller``
and ``plant`` can raise them without importing ``flightlog``; ``flightlog.errors``
re-exports them and adds the I/O errors.  The CLI turns any
:class:`FlightlogError` into one line on stderr and a non-zero exit.
"""

from __future__ import annotations

import re

_NUMPY_REPR = re.compile(
    r"np\.(?:float|int|uint|complex|str_|bytes_)\w*\((.*?)\)|np\.(True|False)_"
)


def plain_text(text: str) -> str:
    """``text`` without numpy scalar reprs: ``np.float64(0.5)`` -> ``0.5``, ``np.True_`` ->
    ``True`` (what an f-string's ``!r`` of a numpy value puts in a message)."""
    return _NUMPY_REPR.sub(lambda m: m.group(1) if m.group(1) is not None else m.group(2), text)


class FlightlogError(Exception):
    """Root of every error a user can cause with a bad file, parameter or input."""


class FlightlogWarning(UserWarning):
    """Something was repaired or looks suspicious; the result is still usable."""


class ParameterError(FlightlogError):
    """A parameter (TOML key, dataclass field) is unknown or has a bad value."""

    def __init__(self, key: str, reason: str) -> None:
        self.key = key
        self.reason = plain_text(reason)
        super().__init__(f"parameter {key!r}: {self.reason}")


class InputError(FlightlogError):
    """A sample fed to the controller is unusable (NaN, time going backwards, ...)."""

    def __init__(self, field: str, index: int | None, reason: str) -> None:
        self.field = field
        self.index = index
        self.reason = plain_text(reason)
        where = f" at sample {index}" if index is not None else ""
        super().__init__(f"input {field!r}{where}: {self.reason}")
