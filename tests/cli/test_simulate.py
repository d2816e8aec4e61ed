"""``flightlog simulate``: every writer format, replay reproduces the closed loop, bad input."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from controller import TRACE_COLUMNS, ControllerParams
from flightlog.run.replay import replay
from flightlog.run.trace_io import read_trace
from plant.builtin import paper_test_1
from sim import simulate

SHORT = """
name = "short-throw"
duration = 5.0
[hand]
t_grab = 0.2
t_lift = 1.0
t_push = 1.3
[pilot]
t_land = 3.5
"""


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    p = tmp_path / "short.toml"
    p.write_text(SHORT)
    return p


def test_csv_replays_to_the_simulations_own_trace(
    scenario_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "throw.csv"
    trace_out = tmp_path / "throw.trace.parquet"
    args = [str(scenario_file), "--out", str(out), "--variant", "robust", "--seed", "4"]
    assert main(["simulate", *args, "--trace", str(trace_out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["outcome"]["recovered"] is True
    sim = read_trace(trace_out)
    replayed = replay(out, ControllerParams(variant="robust")).trace
    assert replayed.data.shape == sim.data.shape
    for name in TRACE_COLUMNS:
        np.testing.assert_allclose(replayed[name], sim[name], rtol=0, atol=1e-12, err_msg=name)
    # the CSV has no truth stream: the replay knows the controller's events, not the ground's
    assert replayed.events.ground is None and sim.events.ground is not None
    assert replayed.events == sim.events.with_ground(None)


@pytest.mark.parametrize(("name", "fmt"), [("t.mcap", None), ("t.bag", None), ("bag2", None),
                                           ("bag2m", "ros2bag-mcap")])  # fmt: skip
def test_every_writer_format_replays_like_the_recording(
    scenario_file: Path, tmp_path: Path, name: str, fmt: str | None,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    out = tmp_path / name
    args = ["simulate", str(scenario_file), "--out", str(out), "--variant", "robust"]
    if fmt:
        args += ["--format", fmt]
    assert main(args) == 0
    assert "recovered" in capsys.readouterr().out
    result = replay(out, ControllerParams(variant="robust"))
    assert sorted(result.log.streams) == [
        "altitude", "attitude", "controller", "imu", "pilot", "truth",
    ]  # fmt: skip
    # the log's own controller stream against what its replay computes; rotor speeds are
    # sqrt(f / k_f), so a motor the mixer saturates at zero turns a 1e-16 N rounding
    # difference in f into 4e-6 rad/s: they get a tolerance of their own
    exact = [v for k, v in result.comparison.items() if not k.startswith("omega_")]
    assert max(exact) < 1e-9
    assert max(v for k, v in result.comparison.items() if k.startswith("omega_")) < 1e-4
    assert result.log["truth"]["z"].min() >= 0.0


def test_simulated_log_carries_the_truth(tmp_path: Path) -> None:
    from flightlog.importers import open_log
    from flightlog.run.to_log import result_to_log
    from flightlog.writers import write_log

    s = paper_test_1()
    s = s.replace(
        hand=dataclasses.replace(s.hand, t_grab=0.2, t_lift=1.0, t_push=1.3), duration=4.0
    )
    r = simulate(s, ControllerParams(variant="robust"))
    write_log(result_to_log(r, truth_rate=25.0), tmp_path / "x.mcap")
    log = open_log(tmp_path / "x.mcap")
    truth = log["truth"]
    assert len(truth) == pytest.approx(len(r.trace) / 8, abs=1)
    np.testing.assert_allclose(truth["z"].to_numpy(), r["z"][::8], rtol=0, atol=1e-12)


def test_failed_throw_outcome_as_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "fail.csv"
    assert main(["simulate", "failed-low-release", "--out", str(out), "--json"]) == 0
    o = json.loads(capsys.readouterr().out)["outcome"]
    assert o["crashed"] is True and o["impact_speed"] > 2.0


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[hand]\nwobble = 1\n", "hand.wobble"),
        ("[hand]\npush_duration = -1.0\n", "hand.push_duration"),
        ("[pilot]\nq_usr = [2.0, 0.0, 0.0, 0.0]\n", "pilot.q_usr"),
    ],
)
def test_bad_scenario_is_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        text: str, needle: str) -> None:  # fmt: skip
    bad = tmp_path / "bad.toml"
    bad.write_text(text)
    assert main(["simulate", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_unliftable_airframe_is_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params = tmp_path / "p.toml"
    params.write_text("[airframe]\nf_max = 0.5\n")
    code = main(
        ["simulate", "paper-test-1", "--out", str(tmp_path / "x.csv"), "--params", str(params)]
    )
    assert code == 2
    assert "airframe.f_max" in capsys.readouterr().err


def test_unknown_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "paper-test-9", "--out", str(tmp_path / "x.csv")]) == 2
    assert "paper-test-1" in capsys.readouterr().err
