"""Arithmetic across a stream's columns without (N, k) temporaries; columns as one array.

Why (issue 27): on a 10 M-row log, ``np.linalg.norm(frame[cols].to_numpy(), axis=1)``
holds the (N, 3) copy and its squares at once (480 MB more than the result), and the
anomaly check's quaternion products another (N, 4) pair; these functions accumulate a
column at a time and work in blocks, so a temporary is one column or one block.  The
sums run in the order numpy's row reduction runs them (first column, plus the second,
plus the third), so every result is bit for bit the one of the (N, k) expression
(``tests/flightlog/test_columns.py``).  :func:`stacked` and :func:`packed` give the
``(N, k)`` arrays the controller reads, shared with the stream where they can be.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller.rows import sum_of_products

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
    cols = [column(frame, name) for name in names]
    out = sum_of_products((x, x) for x in cols)
    np.sqrt(out, out=out)
    return out


def row_dot_next(frame: Any, names: Sequence[str]) -> FloatArray:
    """``np.sum(q[:-1] * q[1:], axis=1)`` for ``q = frame[names].to_numpy(float)``:
    each row's dot product with the next row, ``(N-1,)``."""
    return dot_next([column(frame, name) for name in names])


def dot_next(cols: Sequence[FloatArray]) -> FloatArray:
    """Each row's dot product with the next row, ``(N-1,)``, of the ``(N,)`` columns
    ``cols`` (:func:`row_dot_next` of a frame's)."""
    return sum_of_products((x[:-1], x[1:]) for x in cols)


def stacked(frame: Any, names: Sequence[str]) -> FloatArray:
    """Columns ``names`` as one C-contiguous ``(N, len(names))`` float64 array, made once
    (``frame[names].to_numpy()`` copied the columns into a frame, then gave a
    column-major view that the controller copied again: 1.6 GB of a 10 M-row log).

    Columns that are already the columns of one such array, in order (:func:`packed`'s,
    the estimated attitude's of :func:`flightlog.log.attitude.estimate_attitude`), give
    a read-only view of it, no copy; otherwise the result is a new, writable array.
    """
    arrays = [column(frame, name) for name in names]
    whole = _columns_of_one_array(arrays)
    if whole is not None:
        return whole
    out = np.empty((len(frame), len(arrays)), np.float64)
    for j, x in enumerate(arrays):
        out[:, j] = x
    return out


def _columns_of_one_array(arrays: list[FloatArray]) -> FloatArray | None:
    """The C-contiguous ``(N, k)`` array whose columns 0..k-1 ``arrays`` are (by address
    and stride), as a read-only view; None when they are not, or when the memory they
    view can be written (through its owner: a user's array a frame was built on)."""
    k, n, item = len(arrays), len(arrays[0]), 8
    if n < 2 or any(a.dtype != np.float64 or a.ndim != 1 or len(a) != n for a in arrays):
        return None
    if any(_owner(a).flags.writeable for a in arrays):
        return None
    start = arrays[0].__array_interface__["data"][0]
    for j, a in enumerate(arrays):
        if a.strides != (k * item,) or a.__array_interface__["data"][0] != start + j * item:
            return None
    view: FloatArray = np.lib.stride_tricks.as_strided(
        arrays[0], shape=(n, k), strides=(k * item, item), writeable=False
    )
    return view


ACC, GYRO = ("acc_x", "acc_y", "acc_z"), ("gyro_x", "gyro_y", "gyro_z")
"""The IMU stream's specific force and rate columns."""


def _owner(a: npt.NDArray[Any]) -> npt.NDArray[Any]:
    """The array that owns ``a``'s memory (``a`` itself, or the last array of its bases)."""
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a


VECTOR_COLUMNS: dict[str, tuple[tuple[str, ...], ...]] = {"imu": (ACC, GYRO)}
"""Columns of a role that :func:`packed` keeps as the columns of one ``(N, 3)`` array."""


def packed(frame: pd.DataFrame, groups: tuple[tuple[str, ...], ...]) -> pd.DataFrame:
    """``frame`` with each group of float columns held as the columns of one C-contiguous,
    read-only ``(N, k)`` array (the same values; every other column as it was).

    Why (issue 27): the controller reads acc and gyro as ``(N, 3)`` arrays; held so, the
    stream's columns are those arrays and :func:`stacked` hands them over without a
    copy (480 MB less at 10 M rows on pandas 3, which keeps a frame's arrays).
    Read-only: pandas refuses to set values in place, or copies first, so nothing writes
    through a stream into a replay's inputs.  A frame packed already is returned as it is.
    """
    todo = [g for g in groups if all(c in frame.columns for c in g)]
    if not todo or frame.columns.duplicated().any():
        return frame
    if all(_columns_of_one_array([column(frame, c) for c in g]) is not None for g in todo):
        return frame  # packed already
    # every other column copied: a view would keep the whole of the frame's 2-D block
    # (read_csv's, with the old acc and gyro in it) alive beside the new arrays
    grouped = {c for g in todo for c in g}
    columns: dict[str, Any] = {
        c: None if c in grouped else frame[c].copy(deep=True) for c in frame.columns
    }
    for group in todo:
        block = stacked(frame, group)  # (a view of a group that is packed already)
        block.flags.writeable = False
        columns.update({c: block[:, j] for j, c in enumerate(group)})
    return pd.DataFrame(columns, index=frame.index, copy=False)


def moving_mean(
    t: FloatArray, x: FloatArray, width: float, out: FloatArray | None = None
) -> FloatArray:
    """Mean of ``x`` over ``[t - width/2, t + width/2]`` (irregular sampling allowed),
    ``t`` in increasing order; computed a block of rows at a time, into ``out`` when
    given (which may be ``x`` itself: the means are made from ``x``'s running sum)."""
    c = np.empty(len(x) + 1, np.float64)
    c[0] = 0.0
    np.cumsum(x, out=c[1:])
    if out is None:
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
