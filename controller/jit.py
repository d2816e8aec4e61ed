"""Typed wrapper around numba's ``njit``.

The controller and the plant are written once, as plain Python functions on
floats and tuples, and compiled with numba so that the same code serves a
single ``step`` call, a 3.6 M-sample open-loop replay and a batch of 1000
simulated vehicles.  ``cache=True`` keeps the compiled machine code on disk
beside the sources, so only the very first call on a machine pays the compile
time (``benchmarks/bench_controller.py`` prints it).  Set ``NUMBA_DISABLE_JIT=1``
to run everything as plain Python (slow, but debuggable).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

F = TypeVar("F", bound=Callable[..., Any])


def jit(fn: F) -> F:
    """Compile ``fn`` in nopython mode with an on-disk cache, keeping its type."""
    return cast(F, numba.njit(cache=True, error_model="numpy")(fn))
