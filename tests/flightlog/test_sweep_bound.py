"""The ESC drawn per throw and the physical bound in a sweep's table (issue 20)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from controller.errors import ParameterError
from flightlog.sweep.chunk import run_chunk
from flightlog.sweep.load import load_spec
from flightlog.sweep.spec import draw_throw

MANY = """
seed = 4
throws = 60
chunk = 60
duration = 4.0
lift = 1.0
[attitude]
mode = "uniform"
[spin]
x = [-6, 6]
y = [-6, 6]
z = [-6, 6]
[push]
acceleration = [10, 30]
duration = [0.15, 0.25]
elevation = [-20, 90]
[release]
height = [0.6, 3.0]
[airframe]
esc_startup = [0.0, 1.0]
tau_motor = [0.015, 0.03]
[gps]
fraction = 1.0
[[compare]]
variant = "default"
[[compare]]
label = "errata"
variant = "paper-errata"
[[compare]]
label = "paper"
variant = "paper"
[[compare]]
contender = "ardupilot-throw"
[[compare]]
label = "ardupilot-spinning"
contender = "ardupilot-throw"
settings = { THROW_MOT_START = 1 }
[[compare]]
contender = "px4-throw"
"""


@pytest.fixture(scope="module")
def table(tmp_path_factory: pytest.TempPathFactory) -> pd.DataFrame:
    p = tmp_path_factory.mktemp("bound") / "many.toml"
    p.write_text(MANY)
    spec = load_spec(p)
    return run_chunk(spec, 0)


def test_no_contender_beats_the_bound(table: pd.DataFrame) -> None:
    # six contenders, low and high releases (0.6-3 m, some thrown down), ESCs of 0-1 s
    t = table
    assert {"esc_startup", "tau_motor", "recoverable", "bound_class"} <= set(t.columns)
    unrecoverable = t[~t["recoverable"]]
    # the bound is not vacuous: it rules out a good share of the throws ...
    assert 0.1 < len(unrecoverable) / len(t) < 0.9
    # ... and on none of them did any contender recover, or even stay off the ground
    assert unrecoverable["crashed"].all()
    assert not (unrecoverable["recovered"] & ~unrecoverable["crashed"]).any()
    # where it says recoverable, something often does recover (its tightness, measured)
    ok = t["recovered"] & ~t["crashed"]
    some = ok.groupby(t["throw"]).any()
    rec = t.groupby("throw")["recoverable"].any()
    assert some[rec].mean() > 0.1  # 23 % here: the bound is optimistic, not tight


def test_the_drawn_hardware_is_every_contenders(table: pd.DataFrame) -> None:
    by = table.groupby("throw")
    assert (by["esc_startup"].nunique() == 1).all() and (by["tau_motor"].nunique() == 1).all()
    assert table["esc_startup"].between(0.0, 1.0).all()
    assert table["tau_motor"].between(0.015, 0.03).all()
    assert table["esc_startup"].std() > 0.2  # drawn, not fixed
    # the class of a contender: motors spinning in the hand pay no start-up
    cls = table.groupby("contender")["bound_class"].first()
    assert cls["ardupilot-spinning"] == "idle"
    assert (cls.drop("ardupilot-spinning") == "launch").all()
    launch = table[table["bound_class"] == "launch"].groupby("throw")["recoverable"]
    assert (launch.nunique() == 1).all()  # one bound per throw and class
    idle = table[table["bound_class"] == "idle"].set_index("throw")["recoverable"]
    assert (idle >= launch.first()).all()  # the earlier start only helps


def _spec(tmp_path: Path, airframe: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(f"seed = 2\nthrows = 4\n[airframe]\nmass = 0.05\n{airframe}\n")
    return p


def test_esc_startup_a_scalar_a_range_and_bad_values(tmp_path: Path) -> None:
    fixed = load_spec(_spec(tmp_path, "esc_startup = 0.15"))
    assert {draw_throw(fixed, i)["esc_startup"] for i in range(4)} == {0.15}
    assert math.isnan(draw_throw(fixed, 0)["tau_motor"])  # not given: each contender's own
    ranged = load_spec(_spec(tmp_path, "esc_startup = [0.1, 1.0]\ntau_motor = [0.015, 0.03]"))
    vals = np.array([draw_throw(ranged, i)["esc_startup"] for i in range(4)])
    assert ((vals >= 0.1) & (vals <= 1.0)).all() and len(set(vals)) == 4
    # drawing the hardware leaves every earlier draw as it was
    plain = load_spec(_spec(tmp_path, ""))
    a, b = draw_throw(plain, 3), draw_throw(ranged, 3)
    assert {k: v for k, v in a.items() if k not in ("esc_startup", "tau_motor")} == {
        k: v for k, v in b.items() if k not in ("esc_startup", "tau_motor")
    }
    for text, words in (
        ("esc_startup = -0.1", "airframe.esc_startup"),
        ("tau_motor = 0.0", "airframe.tau_motor"),
        ("esc_startup = [1.0, 0.5]", "airframe.esc_startup"),
        ("esc = 0.2", "esc_startup"),
    ):
        with pytest.raises(ParameterError, match=words):
            load_spec(_spec(tmp_path, text))


def test_the_report_shows_the_esc_figure_and_the_bound(table: pd.DataFrame, tmp_path: Path) -> None:
    from flightlog.sweep.hardware import bound_table, esc_table, tightness
    from flightlog.sweep.report import write_report

    page = write_report(table, tmp_path / "r").read_text()
    assert 'alt="esc"' in page and "Against the physical bound" in page
    assert (tmp_path / "r" / "esc.csv").exists() and (tmp_path / "r" / "bound.csv").exists()
    b = bound_table(table).set_index("contender")
    assert (b["won where the bound says no"] == 0).all()
    ok = (table["recovered"] & ~table["crashed"]).groupby(table["contender"]).mean()
    assert np.allclose(b["success [%]"], 100 * ok[b.index])
    # every throw in exactly one ESC bin per contender
    e = esc_table(table)
    assert (e.groupby("contender")["throws"].sum() == table["throw"].nunique()).all()
    assert 0.0 <= tightness(table)["launch"] <= 1.0
    # a table without the columns (written before them) gets neither
    old = table.drop(columns=["esc_startup", "recoverable", "bound_class"])
    page = write_report(old, tmp_path / "old").read_text()
    assert 'alt="esc"' not in page and "physical bound" not in page
