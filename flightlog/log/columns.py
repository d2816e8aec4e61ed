"""Arithmetic across a stream's columns without (N, k) temporaries.

Why (issue 27): on a 10 M-row log, ``np.linalg.norm(frame[cols].to_numpy(), axis=1)``
holds the (N, 3) copy and its squares at once (480 MB more than the result), and the
anomaly check's quaternion products another (N, 4) pair; these functions accumulate a
column at a time and work in blocks, so a temporary is one column or one block.  The
sums run in the order numpy's row reduction runs them (first column, plus the second,
plus the third), so every result is bit for bit the one of the (N, k) expression
(``tests/flightlog/test_columns.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

BLOCK = 1 << 22
"""Rows per block where a function works block by block: 32 MB a float column, which
glibc's allocator maps on its own and returns to the system when freed (its threshold
rises to 32 MB; blocks of 1 M rows stayed in the heap and the 10 M-row replay's peak
grew by 180 MB)."""


def column(frame: Any, name: str) -> FloatArray:
    """``frame[name]`` as float64 (a view where the frame holds float64 already)."""
    return np.asarray(frame[name].to_numpy(dtype=np.float64), dtype=np.float64)


def row_norm(frame: Any, names: Sequence[str]) -> FloatArray:
    """``np.linalg.norm(frame[names].to_numpy(float), axis=1)``, a column at a time."""
    out = np.zeros(len(frame), np.float64)
    for k, name in enumerate(names):
        x = column(frame, name)
        if k == 0:
            np.multiply(x, x, out=out)
        else:
            out += x * x
    np.sqrt(out, out=out)
    return out


def row_dot_next(frame: Any, names: Sequence[str]) -> FloatArray:
    """``np.sum(q[:-1] * q[1:], axis=1)`` for ``q = frame[names].to_numpy(float)``:
    each row's dot product with the next row, ``(N-1,)``."""
    n = max(len(frame) - 1, 0)
    out = np.zeros(n, np.float64)
    for k, name in enumerate(names):
        x = column(frame, name)
        if k == 0:
            np.multiply(x[:-1], x[1:], out=out)
        else:
            out += x[:-1] * x[1:]
    return out


def moving_mean(t: FloatArray, x: FloatArray, width: float) -> FloatArray:
    """Mean of ``x`` over ``[t - width/2, t + width/2]`` (irregular sampling allowed),
    ``t`` in increasing order; computed a block of rows at a time."""
    c = np.empty(len(x) + 1, np.float64)
    c[0] = 0.0
    np.cumsum(x, out=c[1:])
    out = np.empty(len(t), np.float64)
    for i in range(0, len(t), BLOCK):  # (c[hi] - c[lo]) / max(hi - lo, 1), in place
        tb, ob = t[i : i + BLOCK], out[i : i + BLOCK]
        lo = np.searchsorted(t, tb - width / 2, side="left")
        hi = np.searchsorted(t, tb + width / 2, side="right")
        np.take(c, hi, out=ob)
        ob -= np.take(c, lo)
        hi -= lo
        ob /= np.maximum(hi, 1, out=hi)
    return out
