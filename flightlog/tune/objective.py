"""What a trial scored: the outcome counts of its sweep, the objective, the constraints.

The objective is lexicographic: more throws "recovered and flew on", then a lower
median time from release to recovery, then less altitude lost (both medians over
the throws that recovered and flew on).  :func:`rank_key` is that order, exact, and
picks the best trial.  The optimiser needs one number, :func:`score`::

    score = k / n - (s_t + s_z / 10) / (4 n),   s_t = t / (t + 1 s),  s_z = z / (z + 1 m)

with ``k`` of ``n`` throws recovered, ``t`` and ``z`` the two medians.  The
tie-breaking part is below ``1.1 / (4 n)``, less than one throw, so one more
recovered throw always scores higher, and among equal counts a faster, then a
shallower recovery does (the order of :func:`rank_key` up to the ``z``-term's weight).

A constraint ``metric <= bound`` is handed to the sampler as ``metric - bound``
(feasible when <= 0; TPE's ``constraints_func``); a share is compared as a count
of the same throws, so "crashes <= table1" means not one crash more.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

from flightlog.sweep.tally import categories
from flightlog.tune.spec import Constraint
from sim.outcome import CATEGORIES, RECOVERED


@dataclass(frozen=True)
class Metrics:
    """Outcome counts and medians of one controller on a set of throws."""

    n: int
    recovered: int
    crashes: int
    diverged: int
    median_recovery_time: float
    median_altitude_lost: float
    counts: dict[str, int]

    @property
    def share(self) -> float:
        """Share "recovered and flew on" [-]."""
        return self.recovered / self.n if self.n else math.nan

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (medians of no throw are None)."""
        d = asdict(self)
        for k in ("median_recovery_time", "median_altitude_lost"):
            if not math.isfinite(d[k]):
                d[k] = None
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Metrics:
        """Inverse of :meth:`to_dict`."""
        kw = dict(d)
        for k in ("median_recovery_time", "median_altitude_lost"):
            kw[k] = math.nan if kw[k] is None else float(kw[k])
        kw["counts"] = {str(k): int(v) for k, v in kw["counts"].items()}
        return cls(**kw)


def metrics(table: pd.DataFrame) -> Metrics:
    """:class:`Metrics` of a one-contender sweep table."""
    cat = categories(table)
    ok = (cat == RECOVERED).to_numpy()
    t = table.loc[ok, "time_to_recover"].to_numpy(dtype=float)
    z = table.loc[ok, "altitude_lost"].to_numpy(dtype=float)
    return Metrics(
        n=len(table),
        recovered=int(ok.sum()),
        crashes=int(table["crashed"].astype(bool).sum()),
        diverged=int(table["diverged"].astype(bool).sum()),
        median_recovery_time=float(np.median(t)) if len(t) else math.nan,
        median_altitude_lost=float(np.median(z)) if len(z) else math.nan,
        counts={c: int((cat == c).sum()) for c in CATEGORIES},
    )


def _squash(x: float, unit: float) -> float:
    return 1.0 if not math.isfinite(x) else max(x, 0.0) / (max(x, 0.0) + unit)


def score(m: Metrics) -> float:
    """The number the optimiser maximises (module docstring)."""
    tie = _squash(m.median_recovery_time, 1.0) + _squash(m.median_altitude_lost, 1.0) / 10
    return m.recovered / m.n - tie / (4 * m.n)


def rank_key(m: Metrics) -> tuple[float, float, float]:
    """Smaller is better: (-recovered share, median recovery time, median altitude lost)."""
    t = m.median_recovery_time if math.isfinite(m.median_recovery_time) else math.inf
    z = m.median_altitude_lost if math.isfinite(m.median_altitude_lost) else math.inf
    return (-m.share, t, z)


def metric_value(m: Metrics, name: str) -> float:
    """A constraint metric of :data:`flightlog.tune.spec.METRICS` (shares as fractions)."""
    if name in ("crashes", "diverged"):
        return float(getattr(m, name)) / m.n
    return float(getattr(m, name))


def violations(m: Metrics, constraints: Sequence[Constraint], base: Metrics) -> list[float]:
    """One value per constraint, <= 0 when it holds (a median of no throw violates by 1e6)."""
    out = []
    for c in constraints:
        if c.metric in ("crashes", "diverged") and c.bound is None:
            v = float(getattr(m, c.metric) - getattr(base, c.metric))  # counts: same throws
        else:
            bound = metric_value(base, c.metric) if c.bound is None else c.bound
            x = metric_value(m, c.metric)
            if not (math.isfinite(x) and math.isfinite(bound)):
                out.append(1e6)
                continue
            v = x - bound
        out.append(v if c.op == "<=" else -v)
    return out
