"""Row-wise norms of ``(N, k)`` arrays, a column at a time.

Why (issue 27): ``np.linalg.norm(a, axis=1)`` on a (10 M, 3) array takes 1.4 s here;
numpy's reduction over rows of three or four runs its loop once per row.  Summing the
squared columns in the order that reduction sums them (the first, plus the second,
plus the third) gives the same bits in 0.06 s (``tests/controller/test_rows.py``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def sum_of_products(pairs: Iterable[tuple[FloatArray, FloatArray]]) -> FloatArray:
    """``0 + a_0 * b_0 + a_1 * b_1 + ...`` of equal-length 1-D arrays, summed in that
    order (the order numpy's row reduction sums a row in, from its identity: a zero sum
    is +0.0 as there), one temporary column at a time."""
    out: FloatArray | None = None
    for a, b in pairs:
        if out is None:
            out = np.multiply(a, b, dtype=np.float64)
            out += 0.0  # -0.0 -> +0.0; every other value unchanged
        else:
            out += a * b
    if out is None:
        raise ValueError("sum_of_products takes at least one pair of columns")
    return out


def row_norms(a: npt.ArrayLike) -> FloatArray:
    """``np.linalg.norm(a, axis=1)`` of a 2-D array, bit for bit (as float64)."""
    x = np.asarray(a, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] == 0:
        raise ValueError(f"row_norms takes an (N, k) array with k >= 1, not shape {x.shape}")
    out = sum_of_products((x[:, k], x[:, k]) for k in range(x.shape[1]))
    np.sqrt(out, out=out)
    return out
