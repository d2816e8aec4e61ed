"""Proof on throws the search never saw: the tuned set and the starting one, paired.

The validation throws are drawn with another seed (``[tune.validation] seed``,
refused when equal to the tuning seed), from the tune file's distributions or
another sweep file's, and flown by both controllers: every throw is flown twice,
so the comparison is paired.  Reported:

* each controller's share "recovered and flew on" with its 95 % Wilson interval
  (:func:`flightlog.sweep.tally.wilson`);
* the margin (tuned minus starting share) with the 95 % interval of Newcombe's
  method 10 for paired proportions (Newcombe 1998, "Improved confidence intervals
  for the difference between binomial proportions based on paired data", Stat.
  Med. 17:2635-2650: the Wilson intervals of both shares combined by "square and
  add", with the continuity-corrected correlation of the pair), which
  :func:`paired_margin` implements; it uses the discordant throws, those one
  controller recovers and the other does not;
* a verdict in words: the gain survives validation only when the interval lies
  above zero.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pandas as pd

from flightlog.sweep.tally import categories, wilson
from sim.outcome import RECOVERED

Z95 = 1.959963984540054
"""The 97.5 % normal quantile (a 95 % two-sided interval)."""


def newcombe_paired(both: int, only_a: int, only_b: int, neither: int,
                    z: float = Z95) -> tuple[float, float]:  # fmt: skip
    """95 % interval of ``p_a - p_b`` from a paired 2x2 table (Newcombe 1998, method 10).

    ``both``: throws both succeed; ``only_a``: a succeeds, b fails; ``only_b``; ``neither``.
    """
    n = both + only_a + only_b + neither
    if n == 0:
        return (math.nan, math.nan)
    a_ok, b_ok = both + only_a, both + only_b
    pa, pb = a_ok / n, b_ok / n
    la, ua = wilson(a_ok, n, z)
    lb, ub = wilson(b_ok, n, z)
    margins = (a_ok, n - a_ok, b_ok, n - b_ok)
    phi = 0.0
    if min(margins) > 0:
        cross = float(both * neither - only_a * only_b)
        if cross > n / 2:
            cross -= n / 2
        elif cross >= 0:
            cross = 0.0
        phi = cross / math.sqrt(math.prod(margins))
    d = pa - pb
    lo = d - math.sqrt((pa - la) ** 2 - 2 * phi * (pa - la) * (ub - pb) + (ub - pb) ** 2)
    hi = d + math.sqrt((pb - lb) ** 2 - 2 * phi * (pb - lb) * (ua - pa) + (ua - pa) ** 2)
    return (max(-1.0, lo), min(1.0, hi))


@dataclass(frozen=True)
class Paired:
    """Two controllers on the same throws: the paired 2x2 table and the margin."""

    tuned: str
    base: str
    both: int
    only_tuned: int
    only_base: int
    neither: int

    @property
    def n(self) -> int:
        """Throws."""
        return self.both + self.only_tuned + self.only_base + self.neither

    @property
    def margin(self) -> float:
        """Tuned share minus the starting share [-]."""
        return (self.only_tuned - self.only_base) / self.n

    @property
    def interval(self) -> tuple[float, float]:
        """95 % Newcombe paired interval of :attr:`margin`."""
        return newcombe_paired(self.both, self.only_tuned, self.only_base, self.neither)

    def share(self, which: str) -> tuple[int, float, float, float]:
        """``(k, share, lo, hi)`` of ``"tuned"`` or ``"base"``, 95 % Wilson."""
        k = self.both + (self.only_tuned if which == "tuned" else self.only_base)
        lo, hi = wilson(k, self.n)
        return k, k / self.n, lo, hi

    def verdict(self) -> str:
        """One plain sentence: does the gain survive validation?"""
        lo, hi = self.interval
        m = (f"{100 * self.margin:+.1f} points (95 % CI {100 * lo:+.1f} to {100 * hi:+.1f}, "
             f"Newcombe paired, {self.n} throws)")  # fmt: skip
        if lo > 0:
            return f"The gain survives validation: {self.tuned} beats {self.base} by {m}."
        if hi < 0:
            return (f"The gain does not survive validation: {self.tuned} is worse than "
                    f"{self.base} by {m}; keep {self.base}.")  # fmt: skip
        return (
            f"The gain does not survive validation: the margin over {self.base} is {m}, "
            f"an interval that includes zero; keep {self.base}, or tune on more throws."
        )


def paired(table: pd.DataFrame, tuned: str, base: str) -> Paired:
    """The paired table of contenders ``tuned`` and ``base`` in a sweep table."""
    ok = table.assign(_ok=categories(table) == RECOVERED)
    wide = ok.pivot(index="throw", columns="contender", values="_ok")
    a, b = wide[tuned].astype(bool), wide[base].astype(bool)
    return Paired(tuned, base, int((a & b).sum()), int((a & ~b).sum()), int((~a & b).sum()),
                  int((~a & ~b).sum()))  # fmt: skip


def losses(table: pd.DataFrame, tuned: str, base: str) -> pd.DataFrame:
    """Throws ``base`` recovers and ``tuned`` does not: what each did, and the release."""
    cat = categories(table)
    t = table.assign(outcome=cat)
    a = t[t["contender"] == tuned].set_index("throw")
    b = t[t["contender"] == base].set_index("throw")
    lost = b.index[(b["outcome"] == RECOVERED) & (a.loc[b.index, "outcome"] != RECOVERED)]
    cols = [c for c in ("seed", "release_tilt", "attitude_class", "release_speed", "spin_norm",
                        "release_height") if c in b]  # fmt: skip
    cols += [c for c in b.columns if "esc_startup" in c]
    out = b.loc[lost, cols].copy()
    out.insert(0, f"{tuned} outcome", a.loc[lost, "outcome"])
    out.index.name = "throw"
    result: pd.DataFrame = out.reset_index()
    return result
