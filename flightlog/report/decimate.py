"""Min/max envelope decimation: long logs drawn fast, spikes kept.

A 10-minute log at 1 kHz has 600 000 samples per signal, far more than the
pixel columns of a figure.  :func:`envelope` splits the samples into about
``bins`` consecutive groups and keeps, from each, the sample with the smallest
and the one with the largest value, in their time order.  Drawn as a line,
the result covers exactly the pixels the full series would (every extreme,
every single-sample spike), at a few thousand points.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

DEFAULT_BINS = 1600
"""Groups per line: about 1.5 per pixel column of an 1100 px wide figure."""


def envelope(
    t: FloatArray, y: FloatArray, bins: int = DEFAULT_BINS
) -> tuple[FloatArray, FloatArray]:
    """Decimate ``(t, y)`` (both ``(N,)``) to at most ``2 * bins`` points.

    Returns the input unchanged when it is already that short.  NaN samples
    are ignored within a group; a group of only NaN yields NaN (a gap in the
    line, as in the full series).
    """
    n = len(y)
    if n <= 2 * bins or bins < 1:
        return t, y
    size = -(-n // bins)  # ceil
    m = n // size  # full groups
    full = y[: m * size].reshape(m, size)
    imin = np.argmin(np.where(np.isnan(full), np.inf, full), axis=1)
    imax = np.argmax(np.where(np.isnan(full), -np.inf, full), axis=1)
    base = np.arange(m) * size
    first = base + np.minimum(imin, imax)
    second = base + np.maximum(imin, imax)
    idx = np.empty(2 * m, dtype=np.int64)
    idx[0::2] = first
    idx[1::2] = second
    if m * size < n:  # the remainder group
        tail = np.arange(m * size, n)
        yt = y[tail]
        if np.isnan(yt).all():
            extra = np.array([tail[0], tail[-1]])
        else:
            lo = int(tail[np.nanargmin(yt)])
            hi = int(tail[np.nanargmax(yt)])
            extra = np.array(sorted((lo, hi)))
        idx = np.concatenate([idx, extra])
    return t[idx], y[idx]


def window(t: FloatArray, t0: float, t1: float) -> slice:
    """Index slice of the sorted times ``t`` within ``[t0, t1]`` (one sample of margin)."""
    i0 = max(int(np.searchsorted(t, t0, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(t, t1, side="right")) + 1, len(t))
    return slice(i0, i1)
