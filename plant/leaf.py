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

import warnings
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numba

from controller.errors import FlightlogWarning
from controller.jit import CACHE, use_cache_dir

F = TypeVar("F", bound=Callable[..., Any])


def nrt_option_available() -> bool:
    """Whether this numba takes the ``_nrt`` target option.

    ``_nrt`` is undocumented (a ``Mapping`` of ``numba.core.cpu.CPUTargetOptions``,
    numba 0.60-0.61 ``numba/core/options.py`` ``DefaultOptions``); a numba without it
    raises ``KeyError: Unrecognized options`` when a kernel compiles, deep inside the
    compile of whichever kernel calls it.  Checked before any kernel is decorated.
    """
    try:
        from numba.core.cpu import CPUTargetOptions
        from numba.core.options import TargetOptions
    except ImportError:
        return False
    return isinstance(getattr(CPUTargetOptions, "_nrt", None), TargetOptions.Mapping)


NRT_OFF = nrt_option_available()
"""True: leaf kernels compile without the runtime; False: with it (slower, one warning)."""
_warned: list[bool] = []


def leaf_jit(fn: F) -> F:
    """Compile ``fn`` like :func:`controller.jit.jit`, without numba's reference counting.

    Where this numba does not take ``_nrt`` (:func:`nrt_option_available`), ``fn`` is
    compiled with the runtime instead: the same results, the closed loop a little slower,
    and one warning per process saying so.
    """
    options: dict[str, Any] = {"cache": CACHE.enabled, "error_model": "numpy"}
    if NRT_OFF:
        options["_nrt"] = False  # a target option numba's type stubs do not list
    elif not _warned:
        _warned.append(True)
        warnings.warn(
            f"numba {numba.__version__} does not take the _nrt option: the plant's leaf "
            "kernels are compiled with numba's reference counting (same results, closed-loop "
            "simulation slower)",
            FlightlogWarning,
            stacklevel=2,
        )
    use_cache_dir()
    return cast(F, numba.njit(**options)(fn))
