"""Golden regression: the suite checks sample_logs/, and a controller change is caught."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cli.main import main
from controller import ControllerParams, Gains
from flightlog.run import golden

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def test_every_sample_log_matches_its_golden(capsys: pytest.CaptureFixture[str]) -> None:
    pairs = golden.golden_pairs(SAMPLES)
    assert pairs, "sample_logs/ has no goldens"
    assert main(["golden", "check", str(SAMPLES)]) == 0
    out = capsys.readouterr().out
    assert f"{len(pairs)} of {len(pairs)} replays match their goldens" in out


def copy_samples(tmp_path: Path) -> Path:
    d = tmp_path / "samples"
    d.mkdir()
    for f in SAMPLES.glob("synthetic-throw*"):
        shutil.copy(f, d / f.name)
    return d


def test_a_gain_change_departs_and_says_when(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_samples(tmp_path)
    params = tmp_path / "p.toml"
    ControllerParams(gains=Gains(beta_R=5.0)).to_toml(params)
    assert main(["golden", "check", str(d), "--params", str(params)]) == 1
    out = capsys.readouterr().out
    assert "DEPARTS" in out and "gamma_R" in out
    results = golden.check(d, ControllerParams(gains=Gains(beta_R=5.0)))
    gr = next(s for s in results[0].signals if s.name == "gamma_R")
    # gamma_R departs from the push on (2.0 s), when the handover integral starts to leak
    assert gr.first_departure is not None and 2.0 <= gr.first_departure < 4.0
    t_mu = next(s for s in results[0].signals if s.name == "gamma_mu")
    assert not t_mu.departs  # launch detection does not depend on beta_R


def test_update_rewrites_only_when_asked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = copy_samples(tmp_path)
    gold = next(d.glob("*.golden.parquet"))
    before = gold.read_bytes()
    params = tmp_path / "p.toml"
    ControllerParams(gains=Gains(beta_R=5.0)).to_toml(params)
    assert main(["golden", "check", str(d), "--params", str(params)]) == 1
    assert gold.read_bytes() == before  # check never writes
    assert main(["golden", "update", str(d), "--params", str(params)]) == 1  # a dry run
    assert "nothing written: use --force" in capsys.readouterr().err
    assert gold.read_bytes() == before
    assert main(["golden", "update", str(d), "--params", str(params), "--force"]) == 0
    assert "changed beyond tolerance" in capsys.readouterr().out
    assert main(["golden", "check", str(d), "--params", str(params)]) == 0
    assert main(["golden", "check", str(d)]) == 0  # the golden remembers its parameters


def test_tolerance_override(tmp_path: Path) -> None:
    assert golden.tolerance_for("omega_3") == 1e-3
    assert golden.tolerance_for("omega_3", {"omega_*": 0.5}) == 0.5
    assert golden.tolerance_for("gamma_R") == 1e-7
