"""Counting a sweep's outcomes: the category of every row, and the share's interval."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from sim.outcome import RECOVERED, classify

SUCCESS = RECOVERED
"""The category the envelope and the success rate count."""


def categories(table: pd.DataFrame) -> pd.Series:
    """The outcome category of every row: the table's ``outcome`` column, or classified.

    Tables written before the column existed are classified from their
    ``recovered``, ``crashed``, ``diverged`` (and ``launched``, ``applicable``, else
    assumed) columns.
    """
    if "outcome" in table:
        return table["outcome"].astype(str)
    launched = table["launched"] if "launched" in table else np.ones(len(table), dtype=bool)
    flies = table["applicable"] if "applicable" in table else np.ones(len(table), dtype=bool)
    cats = classify(table["recovered"], table["crashed"], table["diverged"], launched, flies)
    return pd.Series(np.asarray(cats), index=table.index, name="outcome")


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a proportion ``k / n``."""
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    # the bounds hold p itself: at k = 0 or k = n, c -/+ h misses 0 or 1 by an ulp
    return (max(0.0, min(p, c - h)), min(1.0, max(p, c + h)))
