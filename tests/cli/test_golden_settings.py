"""Issue 11 item 5: a golden remembers its settings, and ``golden check`` uses them."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from flightlog.log.synthetic import synthetic_throw
from flightlog.run import golden
from flightlog.run.trace_io import read_trace

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def samples(tmp_path: Path) -> Path:
    d = tmp_path / "g"
    d.mkdir()
    for f in SAMPLES.glob("synthetic-throw*"):
        shutil.copy(f, d / f.name)
    return d


def test_update_with_a_variant_then_check_passes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = samples(tmp_path)
    # the literal paper departs from the default ("robust" is now the default's old name)
    assert main(["golden", "check", str(d), "--variant", "paper"]) == 1
    assert main(["golden", "update", str(d), "--variant", "paper", "--force"]) == 0
    capsys.readouterr()
    assert main(["golden", "check", str(d)]) == 0  # replayed with the recorded variant
    assert "1 of 1 replays match" in capsys.readouterr().out
    recorded = read_trace(d / "synthetic-throw.golden.parquet").metadata[golden.SETTINGS_KEY]
    assert recorded["variant"] == "paper" and recorded["params"]["variant"] == "paper"
    # a plain update keeps the recorded settings
    assert main(["golden", "update", str(d), "--force"]) == 0
    assert main(["golden", "check", str(d)]) == 0
    explicit = ["golden", "check", str(d), "--variant", "paper-errata-gated"]
    assert main(explicit) == 1  # explicit: replaces


def test_the_mapping_is_remembered(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "mapped"
    d.mkdir()
    df = synthetic_throw(rate=200.0)
    cols = {"t": "time"} | {f"{s}_{a}": f"{s}{a}" for s in ("acc", "gyro") for a in "xyz"}
    df[list(cols)].rename(columns=cols).to_csv(d / "throw.csv", index=False)
    (d / "map.toml").write_text(
        '[time]\ncolumn = "time"\nunit = "s"\n\n[imu]\n'
        'acc = { columns = ["accx", "accy", "accz"], unit = "m/s^2" }\n'
        'gyro = { columns = ["gyrox", "gyroy", "gyroz"], unit = "rad/s" }\n'
    )
    pd.DataFrame({"t": [0.0]}).to_parquet(d / "throw.golden.parquet")  # a stale placeholder
    assert main(["golden", "update", str(d), "--mapping", str(d / "map.toml"), "--force"]) == 0
    capsys.readouterr()
    assert main(["golden", "check", str(d)]) == 0, capsys.readouterr().out
    meta = read_trace(d / "throw.golden.parquet").metadata[golden.SETTINGS_KEY]
    assert meta["mapping"] == "map.toml"  # relative: the folder can move
    moved = tmp_path / "moved"
    shutil.move(d, moved)
    assert main(["golden", "check", str(moved)]) == 0
