"""The shoot-out sweep: throw-mode contenders in [[compare]], the side-by-side report, replay.

Counts are checked against the table itself (independent recount with pandas)
and against the closed loop flown alone (a sweep row replays exactly).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controller.errors import ParameterError
from flightlog.sweep import parse_spec, run_chunk, write_report
from flightlog.sweep.chunk import fly_throw
from flightlog.sweep.shootout import regime_table, rescues, success_by
from flightlog.sweep.tally import wilson
from sim.contenders import ArduPilotThrow, Px4Throw

SPEC = {
    "seed": 3,
    "throws": 24,
    "chunk": 24,
    "duration": 5.0,
    "lift": 1.5,
    "push": {"acceleration": [30, 60], "duration": 0.3, "elevation": [60, 90]},
    "release": {"height": [2.0, 4.0]},
    "spin": {"x": [-3, 3], "y": [-3, 3], "z": [-3, 3]},
    "gps": {"fraction": 0.5},
    "compare": [
        {"label": "paper", "variant": "paper"},
        {"contender": "ardupilot-throw", "settings": {"THROW_MOT_START": 1}},
        {"contender": "px4-throw"},
    ],
}


@pytest.fixture(scope="module")
def table() -> pd.DataFrame:
    return run_chunk(parse_spec(SPEC), 0)


def test_compare_entries_become_contenders() -> None:
    spec = parse_spec(SPEC)
    labels = [c.label for c in spec.contenders]
    assert labels == ["paper", "ardupilot-throw", "px4-throw"]
    assert spec.contenders[0].strategy is None
    assert spec.contenders[1].strategy == ArduPilotThrow(THROW_MOT_START=1)
    assert spec.contenders[2].strategy == Px4Throw()
    with pytest.raises(ParameterError, match=r"compare\[0\]\.settings\.THROW_NOPE"):
        parse_spec({**SPEC, "compare": [{"contender": "ardupilot-throw",
                                         "settings": {"THROW_NOPE": 1}}]})  # fmt: skip
    with pytest.raises(ParameterError, match=r"unknown 'betaflight-throw'"):
        parse_spec({**SPEC, "compare": [{"contender": "betaflight-throw"}]})
    with pytest.raises(ParameterError, match=r"gps\.fraction"):
        parse_spec({**SPEC, "gps": {"fraction": 2}})


def test_every_contender_flies_the_same_throws(table: pd.DataFrame) -> None:
    per = table.groupby("contender")
    assert per.size().nunique() == 1
    for col in ("release_height", "release_speed", "gps", "attitude_class", "spin_norm"):
        assert per[col].apply(lambda s: tuple(s)).nunique() == 1, col
    assert set(table["attitude_class"]) <= {"upright", "sideways", "inverted"}
    # GPS only matters to the throw modes: ArduPilot never starts without it, and its mode
    # cannot be armed then (requires_GPS()): those throws are "not applicable", PX4's are not
    ap = table[table["contender"] == "ardupilot-throw"]
    assert not ap.loc[~ap["gps"], "launched"].any()
    assert (ap.loc[~ap["gps"], "outcome"] == "not applicable").all()
    assert (ap.loc[ap["gps"], "outcome"] != "not applicable").all()
    assert (table.loc[table["contender"] != "ardupilot-throw", "outcome"] != "not applicable").all()


def test_regime_shares_are_recounts_with_wilson_intervals(table: pd.DataFrame) -> None:
    cells = success_by(table, table["attitude_class"])
    for _, c in cells.iterrows():
        g = table[(table["attitude_class"] == c["regime"]) & (table["contender"] == c["contender"])]
        k = int((g["outcome"] == "recovered and flew on").sum())
        n = int((g["outcome"] != "not applicable").sum())  # neither success nor failure
        assert (c["k"], c["n"]) == (k, n)
        if n:
            assert (c["lo"], c["hi"]) == pytest.approx(wilson(k, n))
    wins = regime_table(table)
    assert set(wins["regime"]) == {"release attitude", "GPS fixes", "release speed",
                                   "spin at release"}  # fmt: skip
    assert wins["wins"].str.len().gt(0).all()
    no_gps = wins[(wins["regime"] == "GPS fixes") & (wins["value"] == "no GPS")].iloc[0]
    assert no_gps["ardupilot-throw"] == "not applicable"


def test_rescues_are_throws_the_paper_loses_and_a_throw_mode_flies(table: pd.DataFrame) -> None:
    res = rescues(table)
    ok = table["outcome"] == "recovered and flew on"
    for i in res["throw"]:
        rows = table[table["throw"] == i]
        assert not ok[rows.index[rows["strategy"] == "paper"]].any()
        assert ok[rows.index[rows["strategy"] != "paper"]].any()


def test_report_has_the_side_by_side_sections(table: pd.DataFrame, tmp_path: Path) -> None:
    page = write_report(table, tmp_path, sweep_file="shoot.toml").read_text()
    assert "Who wins where" in page and "regimes" in page
    assert (tmp_path / "regimes.png").stat().st_size > 10_000
    assert len(pd.read_csv(tmp_path / "who_wins.csv")) == len(regime_table(table))


def test_a_sweep_row_replays_exactly(table: pd.DataFrame) -> None:
    spec = parse_spec(SPEC)
    for i in (0, 7):
        for label, res in fly_throw(spec, i):
            row = table[(table["throw"] == i) & (table["contender"] == label)].iloc[0]
            assert res.outcome.category == row["outcome"]
            np.testing.assert_equal(res.outcome.impact_speed or np.nan, row["impact_speed"])
            np.testing.assert_equal(res.outcome.time_to_recovery or np.nan, row["time_to_recover"])


def test_headline_and_cells_are_recounts() -> None:
    """The headline's shares count successes over the throws a contender can fly, per GPS
    setting and attitude; who wins is decided within each "X @ CELL" cell."""
    from flightlog.sweep.shootout import cell_of, headline

    rows = []
    for label, ok in (("a @ slow", [1, 0, 0, 0]), ("b @ slow", [1, 1, 0, 0]),
                      ("a @ fast", [1, 1, 1, 0]), ("b @ fast", [0, 0, 0, 0])):  # fmt: skip
        for i, good in enumerate(ok):
            gps = i < 2
            out = "recovered and flew on" if good else "crashed before recovery"
            if label.startswith("b") and not gps:
                out = "not applicable"
            rows.append({"contender": label, "throw": i, "gps": gps, "outcome": out,
                         "attitude_class": "upright", "release_speed": 6.0,
                         "spin_norm": 1.0})  # fmt: skip
    t = pd.DataFrame(rows)
    assert cell_of("px4 COM_THROW_SPEED=3 @ esc 0.15 s") == "esc 0.15 s" and cell_of("px4") == ""
    h = headline(t)
    assert (
        h.loc["a @ slow", "GPS upright"] == "50.0" and h.loc["a @ slow", "no GPS upright"] == "0.0"
    )
    assert (
        h.loc["b @ slow", "GPS upright"] == "100.0" and h.loc["b @ slow", "no GPS upright"] == "n/a"
    )
    assert h.loc["b @ slow", "all"] == "100.0"  # 2 of the 2 it can fly
    assert h.loc["a @ fast", "all"] == "75.0"
    wins = regime_table(t)
    gps_row = wins[(wins["regime"] == "GPS fixes") & (wins["value"] == "GPS")].iloc[0]
    assert {"wins (slow)", "wins (fast)"} <= set(wins.columns)
    assert gps_row["wins (fast)"].startswith("a @ fast")
    assert gps_row["b @ fast"].startswith("0 %")
    no_gps = wins[(wins["regime"] == "GPS fixes") & (wins["value"] == "no GPS")].iloc[0]
    assert no_gps["b @ slow"] == "not applicable" and no_gps["wins (slow)"] == "a @ slow"


def test_wilson_intervals_hold_the_share_itself() -> None:
    # the whiskers of every figure are (share - lo, hi - share): a bound that misses an
    # all-or-nothing share by an ulp made matplotlib refuse the shoot-out's regime figure
    for n in range(1, 300):
        for k in range(n + 1):
            lo, hi = wilson(k, n)
            assert 0.0 <= lo <= k / n <= hi <= 1.0, (k, n)
    lo, hi = wilson(0, 20)
    assert lo == 0.0 and hi == pytest.approx(0.1611, abs=1e-4)  # Wilson's closed form
