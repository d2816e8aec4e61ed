"""``leaf_jit``: :func:`controller.jit.jit` for leaf kernels that take arrays but never allocate.

numba reference-counts every array a compiled function receives (an atomic
increment at entry, a decrement at each exit) unless its pruning pass can pair
them up, which it cannot across the early returns of small per-step helpers
such as :func:`plant.dynamics.gate_motors` or :func:`plant.ground.touchdown`.
In the closed loop those atomics were about a quarter of the time of a physics
step (perf on ``benchmarks/bench_sim.py``'s one-vehicle throw: ``NRT_incref`` and
``NRT_decref`` 27 % of the samples).  A function that only reads and writes
arrays its caller owns needs no counts: compiled without the runtime
(``_nrt=False``) it has none.  Such a function must not create arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

from controller.jit import CACHE

F = TypeVar("F", bound=Callable[..., Any])


def leaf_jit(fn: F) -> F:
    """Compile ``fn`` like :func:`controller.jit.jit`, without numba's reference counting."""
    # ``_nrt`` is a target option numba's type stubs do not list
    options: dict[str, Any] = {"cache": CACHE.enabled, "error_model": "numpy", "_nrt": False}
    return cast(F, numba.njit(**options)(fn))
