"""A counter-based random number generator for compiled, batched simulation.

Every vehicle of a batch draws its noise from its own 64-bit ``seed`` and a
counter it advances itself: draw ``k`` is ``splitmix64(seed ^ splitmix64(k))``.
No generator state is shared between vehicles or threads, so a throw's noise
depends only on its seed, never on which batch it ran in, in what order, or on
how many threads ran it.

Seeds come from :func:`vehicle_seeds`: numpy's ``SeedSequence`` over
``(sweep seed, throw index)``, the recommended way to derive independent
streams.  SplitMix64 (Steele, Lea & Flood 2014) passes BigCrush as a hash of a
counter; Box-Muller turns pairs of uniforms into normals.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from controller.jit import jit

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MUL1 = np.uint64(0xBF58476D1CE4E5B9)
_MUL2 = np.uint64(0x94D049BB133111EB)
_S30 = np.uint64(30)
_S27 = np.uint64(27)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_TWO53 = 1.0 / 9007199254740992.0


@jit
def splitmix64(x: np.uint64) -> np.uint64:
    """The SplitMix64 finaliser of ``x`` (a bijection of 64-bit integers)."""
    z = x + _GOLDEN
    z = (z ^ (z >> _S30)) * _MUL1
    z = (z ^ (z >> _S27)) * _MUL2
    return z ^ (z >> _S31)


@jit
def uniform(seed: np.uint64, counter: np.uint64) -> float:
    """Draw ``counter`` of stream ``seed``: a float64 uniform in the open interval (0, 1)."""
    z = splitmix64(seed ^ splitmix64(counter))
    return float(z >> _S11) * _TWO53 + 0.5 * _TWO53


@jit
def normal(seed: np.uint64, counter: np.uint64) -> float:
    """A standard normal from draws ``2 counter`` and ``2 counter + 1`` (Box-Muller)."""
    c = counter + counter
    u1 = uniform(seed, c)
    u2 = uniform(seed, c + np.uint64(1))
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


def vehicle_seeds(
    seed: int, indices: Sequence[int] | npt.NDArray[np.int64]
) -> npt.NDArray[np.uint64]:
    """One 64-bit seed per throw: ``SeedSequence([seed, index])`` for each index."""
    out = np.empty(len(indices), dtype=np.uint64)
    for k, i in enumerate(indices):
        out[k] = np.random.SeedSequence([int(seed), int(i)]).generate_state(1, np.uint64)[0]
    return out
