"""Sweep outcome categories: exclusive, 100 % in all, the same in the table, bars and heat map."""

from __future__ import annotations

import tomllib

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Rectangle

from flightlog.sweep.chunk import run_chunk
from flightlog.sweep.report import CATEGORIES, envelope_figure, outcome_figure, summary_table
from flightlog.sweep.spec import parse_spec
from flightlog.sweep.tally import SUCCESS, categories
from sim.outcome import NOT_APPLICABLE, classify

SWEEP = """
seed = 3
throws = 24
chunk = 24
duration = 3.0
[attitude]
mode = "uniform"
[spin]
z = [-8, 8]
[release]
height = [0.6, 2.5]
[[compare]]
label = "paper"
[[compare]]
label = "robust"
variant = "robust"
"""


def fake_table(n: int = 400, seed: int = 1) -> pd.DataFrame:
    """Outcome rows of two contenders that are not this controller (any contender will do)."""
    rng = np.random.default_rng(seed)
    rows = {
        "contender": np.repeat(["ArduPilot THROW", "PX4 throw"], n // 2),
        "throw": np.tile(np.arange(n // 2), 2),
        "recovered": rng.random(n) < 0.6,
        "crashed": rng.random(n) < 0.3,
        "diverged": rng.random(n) < 0.05,
        "launched": rng.random(n) < 0.95,
        "applicable": rng.random(n) < 0.9,
        "spin_norm": rng.uniform(0, 12, n),
        "release_height": rng.uniform(0.5, 3.0, n),
        "time_to_recover": rng.uniform(0.5, 3.0, n),
        "altitude_lost": rng.uniform(0.0, 1.0, n),
        "impact_speed": rng.uniform(1.0, 8.0, n),
    }
    return pd.DataFrame(rows)


def _shares(table: pd.DataFrame) -> dict[str, dict[str, float]]:
    cats = categories(table)
    return {
        str(c): {k: 100.0 * float((cats[g.index] == k).mean()) for k in CATEGORIES}
        for c, g in table.groupby("contender", sort=False)
    }


@pytest.mark.parametrize("source", ["sweep", "any contender"])
def test_categories_add_up_and_agree_across_table_bars_and_heat_map(source: str) -> None:
    if source == "sweep":
        table = run_chunk(parse_spec(tomllib.loads(SWEEP)), 0)
        # the table's own column is the one classification of its facts
        again = classify(table["recovered"], table["crashed"], table["diverged"], table["launched"],
                         table["applicable"])  # fmt: skip
        assert list(table["outcome"]) == list(again)
    else:
        table = fake_table()
    expected = _shares(table)
    summary = summary_table(table).set_index("contender")
    for contender, shares in expected.items():
        row = summary.loc[contender]
        assert sum(row[f"{k} [%]"] for k in CATEGORIES) == pytest.approx(100.0)
        for k in CATEGORIES:
            assert row[f"{k} [%]"] == pytest.approx(shares[k])
    # the bars: one rectangle per (category, contender), widths = the table's shares
    fig = outcome_figure(table)
    bars = [p for p in fig.axes[0].patches if isinstance(p, Rectangle)]
    widths: dict[tuple[str, float], float] = {}
    for container in fig.axes[0].containers:
        for bar in container:  # type: ignore[attr-defined]
            widths[(container.get_label(), round(bar.get_y() + bar.get_height() / 2))] = (
                bar.get_width()
            )
    assert len(bars) == len(CATEGORIES) * len(expected)
    for y, shares in enumerate(expected.values()):
        total = sum(widths[(k, y)] for k in CATEGORIES)
        assert total == pytest.approx(100.0)
        for k in CATEGORIES:
            assert widths[(k, y)] == pytest.approx(shares[k])
    # the heat map's title counts the same success category, of the applicable throws
    fig = envelope_figure(table)
    for ax, (contender, shares) in zip(fig.axes, expected.items(), strict=False):
        n = int((table["contender"] == contender).sum())
        n_app = round(n * (1 - shares[NOT_APPLICABLE] / 100))
        share = shares[SUCCESS] * n / n_app
        assert ax.get_title() == f"{contender}: {share:.1f} % {SUCCESS} (of {n_app} applicable)"
        assert summary.loc[contender, f"{SUCCESS} of applicable [%]"] == pytest.approx(share)


def test_an_old_table_without_the_outcome_column_is_classified_the_same() -> None:
    table = fake_table()
    table["outcome"] = classify(
        table["recovered"], table["crashed"], table["diverged"], table["launched"],
        table["applicable"],
    )  # fmt: skip
    old = table.drop(columns=["outcome"])
    pd.testing.assert_frame_equal(summary_table(old), summary_table(table))
