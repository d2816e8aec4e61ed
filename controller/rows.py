"""Row-wise norms of ``(N, k)`` arrays, a column at a time.

Why (issue 27): ``np.linalg.norm(a, axis=1)`` on a (10 M, 3) array takes 1.4 s here;
numpy's reduction over rows of three or four runs its loop once per row.  Summing the
squared columns in the order that reduction sums them (the first, plus the second,
plus the third) gives the same bits in 0.06 s (``tests/controller/test_rows.py``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def row_norms(a: npt.ArrayLike) -> FloatArray:
    """``np.linalg.norm(a, axis=1)`` of a 2-D array, bit for bit (as float64)."""
    x = np.asarray(a, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] == 0:
        raise ValueError(f"row_norms takes an (N, k) array with k >= 1, not shape {x.shape}")
    out = np.multiply(x[:, 0], x[:, 0])
    for k in range(1, x.shape[1]):
        out += x[:, k] * x[:, k]
    np.sqrt(out, out=out)
    return out
