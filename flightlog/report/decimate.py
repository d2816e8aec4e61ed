"""Min/max envelope decimation: long logs drawn fast, spikes kept.

A 10-minute log at 1 kHz has 600 000 samples per signal, far more than the
pixel columns of a figure.  :func:`envelope` splits the samples into about
``bins`` consecutive groups and keeps, from each, its smallest and its largest
value (NaN ignored), placed at the group's first and last time in the order
the signal moves (rising groups minimum first, falling groups maximum first).
Drawn as a line, the result covers the pixels the full series would, every
extreme and single-sample spike included, at a few thousand points.

It works on a whole ``(N, k)`` table at once with two reductions, so the
Trace's 45 signals are decimated in one pass over its memory.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

DEFAULT_BINS = 1600
"""Groups per line: about 1.5 per pixel column of an 1100 px wide figure."""


def _groups(t: FloatArray, y: FloatArray, size: int) -> tuple[FloatArray, FloatArray]:
    """Envelope of ``y`` (``(n, ...)``, ``n`` a multiple of ``size``) in groups of ``size``."""
    m = len(y) // size
    block = y.reshape(m, size, *y.shape[1:])
    lo = np.fmin.reduce(block, axis=1)
    hi = np.fmax.reduce(block, axis=1)
    rising = ~(block[:, -1] < block[:, 0])
    out = np.empty((2 * m, *y.shape[1:]))
    out[0::2] = np.where(rising, lo, hi)
    out[1::2] = np.where(rising, hi, lo)
    tt = np.empty(2 * m)
    tt[0::2] = t[0::size]
    tt[1::2] = t[size - 1 :: size]
    return tt, out


def envelope(
    t: FloatArray, y: FloatArray, bins: int = DEFAULT_BINS
) -> tuple[FloatArray, FloatArray]:
    """Decimate ``(t, y)`` to at most ``2 * bins + 2`` rows; ``t`` (N,), ``y`` (N,) or (N, k).

    Returns the input unchanged when it is already that short.  A group of
    only NaN gives NaN (a gap in the line, as in the full series).
    """
    n = len(y)
    if n <= 2 * bins or bins < 1:
        return t, y
    size = -(-n // bins)  # ceil
    full = (n // size) * size
    tt, out = _groups(t[:full], np.ascontiguousarray(y[:full]), size)
    if full < n:  # the remainder, as one more group
        t2, o2 = _groups(t[full:], np.ascontiguousarray(y[full:]), n - full)
        tt, out = np.concatenate([tt, t2]), np.concatenate([out, o2])
    return tt, out


def window(t: FloatArray, t0: float, t1: float) -> slice:
    """Index slice of the sorted times ``t`` within ``[t0, t1]`` (one sample of margin)."""
    i0 = max(int(np.searchsorted(t, t0, side="left")) - 1, 0)
    i1 = min(int(np.searchsorted(t, t1, side="right")) + 1, len(t))
    return slice(i0, i1)
