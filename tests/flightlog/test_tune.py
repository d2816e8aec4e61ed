"""flightlog tune on a small study: resume, determinism, validation seeds, errors, outputs."""

from __future__ import annotations

import math
import random
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cli.main import main
from controller import ControllerParams
from controller.errors import ParameterError
from flightlog.sweep.chunk import fly_throw
from flightlog.sweep.load import load_spec
from flightlog.tune.objective import Metrics, rank_key, score
from flightlog.tune.run import run_tune
from flightlog.tune.spec import load_tune
from flightlog.tune.study import open_study
from flightlog.tune.validate import newcombe_paired
from plant.rng import vehicle_seeds
from sim.outcome import RECOVERED

SWEEP = """
seed = 3
throws = 16
chunk = 8
duration = 5.0
[attitude]
mode = "uniform"
[spin]
x = [-4, 4]
y = [-4, 4]
z = [-6, 6]
[push]
acceleration = [25, 35]
duration = [0.3, 0.4]
elevation = [60, 90]
[release]
height = [1.8, 3.0]
"""

TUNE = """
[tune]
trials = {trials}
seed = {seed}
startup = 2
constraints = ["crashes <= table1"]
[tune.params]
K_p.xy = {{ low = 1.0, high = 10.0, log = true }}
alpha_theta = [0.4, 1.2]
[tune.validation]
throws = 12
"""


def tune_file(tmp_path: Path, trials: int = 4, seed: int = 1, name: str = "t.toml") -> Path:
    p = tmp_path / name
    p.write_text(SWEEP + TUNE.format(trials=trials, seed=seed))
    return p


def trials_of(out: Path) -> pd.DataFrame:
    return pd.read_csv(out / "trials.csv")


def test_resume_ends_with_the_trials_of_a_straight_run(tmp_path: Path) -> None:
    straight = run_tune(tune_file(tmp_path, 4), tmp_path / "a", "inline", show_progress=False)
    # the same study in two goes: 2 trials, a trial left running by a killed run, then 4
    f = tune_file(tmp_path, 2, name="b.toml")
    run_tune(f, tmp_path / "b", "inline", show_progress=False)
    _, tune = load_tune(f)
    study = open_study(tmp_path / "b", tune.study_key, resume=True)
    from optuna.distributions import FloatDistribution

    study.ask({"alpha_theta": FloatDistribution(0.4, 1.2)})  # never told: a killed trial
    f.write_text(f.read_text().replace("trials = 2", "trials = 4"))
    resumed = run_tune(f, tmp_path / "b", "inline", resume=True, show_progress=False)
    a, b = straight.study.trials, resumed.study.trials
    assert len(a) == len(b) == 4
    cols = ["share", "score", "K_p.xy", "alpha_theta"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    assert (straight.out / "tuned.toml").read_text().split("\nvariant")[1] == (
        resumed.out / "tuned.toml"
    ).read_text().split("\nvariant")[1]


def test_resume_refuses_another_study(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_tune(tune_file(tmp_path, 1), tmp_path / "a", "inline", show_progress=False)
    other = tune_file(tmp_path, 1, name="o.toml")
    other.write_text(
        other.read_text().replace("alpha_theta = [0.4, 1.2]", "alpha_theta = [0.3, 1]")
    )
    argv = ["tune", str(other), "--out", str(tmp_path / "a"), "--resume", "--scheduler", "inline"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another study" in err[0]


def test_a_seed_determines_the_study(tmp_path: Path) -> None:
    a = run_tune(tune_file(tmp_path, 4, seed=7), tmp_path / "a", "inline", show_progress=False)
    b = run_tune(tune_file(tmp_path, 4, seed=7, name="b.toml"), tmp_path / "b", "inline",
                 show_progress=False)  # fmt: skip
    c = run_tune(tune_file(tmp_path, 4, seed=8, name="c.toml"), tmp_path / "c", "inline",
                 show_progress=False)  # fmt: skip
    pd.testing.assert_frame_equal(a.study.trials, b.study.trials)
    pd.testing.assert_frame_equal(a.validation, b.validation)
    # trial 0 is Table I for every seed; the sampled ones differ with the seed
    assert a.study.trials["K_p.xy"].iloc[0] == c.study.trials["K_p.xy"].iloc[0] == 3.5
    assert not np.allclose(a.study.trials["K_p.xy"].iloc[1:], c.study.trials["K_p.xy"].iloc[1:])


def test_validation_throws_share_no_seed_with_the_tuning_throws(tmp_path: Path) -> None:
    res = run_tune(tune_file(tmp_path, 1), tmp_path / "a", "inline", show_progress=False)
    tuning = load_spec(tmp_path / "a" / "tuning.toml")
    validation = load_spec(tmp_path / "a" / "validation.toml")
    assert (tuning.seed, validation.seed) == (3, 4)
    assert set(res.validation["seed"]) == {4.0}
    # every random stream of a throw comes from SeedSequence([sweep seed, index])
    n = max(tuning.throws, validation.throws)
    t_entropy = {
        tuple(np.random.SeedSequence([tuning.seed, i]).entropy) for i in range(tuning.throws)
    }
    v_entropy = {tuple(np.random.SeedSequence([validation.seed, i]).entropy) for i in range(n)}
    assert not t_entropy & v_entropy
    t_noise = set(vehicle_seeds(tuning.seed, range(tuning.throws)).tolist())
    v_noise = set(vehicle_seeds(validation.seed, range(validation.throws)).tolist())
    assert not t_noise & v_noise
    # and the same seed is refused
    bad = tune_file(tmp_path, 1, name="bad.toml")
    bad.write_text(bad.read_text().replace("throws = 12", "throws = 12\nseed = 3"))
    with pytest.raises(ParameterError, match="tuning throws' seed"):
        load_tune(bad)


def test_outputs_load_and_replay_as_the_tables_say(tmp_path: Path) -> None:
    res = run_tune(tune_file(tmp_path, 3), tmp_path / "a", "inline", show_progress=False)
    out = tmp_path / "a"
    tuned = ControllerParams.from_toml(out / "tuned.toml")
    assert tuned == res.study.tuned
    head = (out / "tuned.toml").read_text().splitlines()
    assert head[0].startswith("# flightlog tune:") and any("validation:" in h for h in head)
    # sweep takes it (validation.toml names it); a replayed throw is the table's row
    spec = load_spec(out / "validation.toml")
    assert [c.label for c in spec.contenders] == ["Table I", "tuned"]
    for label, flown in fly_throw(spec, 5):
        row = res.validation[
            (res.validation["throw"] == 5) & (res.validation["contender"] == label)
        ]
        assert bool(row["outcome"].iloc[0] == RECOVERED) == (flown.outcome.category == RECOVERED)
    # replay, simulate and compare take it as it is
    cmds = [
        ["replay", "sample_logs/paper-test-1.csv", "--params", str(out / "tuned.toml")],
        ["simulate", "paper-test-1", "--params", str(out / "tuned.toml")],
        ["compare", "sample_logs/paper-test-1.csv", "--params-b", str(out / "tuned.toml"),
         "--report", str(tmp_path / "cmp")],
    ]  # fmt: skip
    for argv in cmds:
        run = subprocess.run([sys.executable, "-m", "cli.main", *argv], capture_output=True,
                             text=True, cwd=Path(__file__).parents[2])  # fmt: skip
        assert run.returncode == 0, (argv, run.stderr)


def test_report_states_the_margin_and_the_replay_commands(tmp_path: Path) -> None:
    from flightlog.tune.report import write_report

    res = run_tune(tune_file(tmp_path, 3), tmp_path / "a", "inline", show_progress=False)
    page = write_report(res, tmp_path / "a" / "report").read_text()
    lo, hi = res.paired.interval
    assert f"{100 * lo:+.1f} to {100 * hi:+.1f}" in page
    assert (
        "validation" in page.lower() and (tmp_path / "a" / "report" / "interactive.html").is_file()
    )
    for throw in res.lost["throw"].head(3):
        assert f"--replay {throw} " in page
    inter = (tmp_path / "a" / "report" / "interactive.html").read_text()
    assert (
        'id="trials"' in inter and "Bokeh" in inter and "http" not in inter.split("<body>")[1][:200]
    )
    rows = inter.split('id="trials"')[1].split("</table>")[0].count("<tr")
    assert rows == len(res.study.trials) + 1  # a row per trial, and the heading


def test_a_local_cluster_flies_the_same_study(tmp_path: Path) -> None:
    a = run_tune(tune_file(tmp_path, 3), tmp_path / "a", "inline", show_progress=False)
    b = run_tune(tune_file(tmp_path, 3, name="b.toml"), tmp_path / "b", None, workers=2,
                 show_progress=False)  # fmt: skip
    pd.testing.assert_frame_equal(a.study.trials, b.study.trials)
    pd.testing.assert_frame_equal(a.validation, b.validation)


BAD = [
    ("K_p.xy = { low = 1.0, high = 10.0, log = true }", "K_q = [1, 2]", "tune.params.K_q"),
    ("alpha_theta = [0.4, 1.2]", "alpha_theta = [1.2, 0.4]", "tune.params.alpha_theta"),
    ("low = 1.0, high = 10.0, log", "low = 0.0, high = 10.0, log", "tune.params.K_p.xy.low"),
    ("startup = 2", "startup = 2\nsampler = 'cma'", "tune.sampler"),
    ("crashes <= table1", "crashs <= table1", "tune.constraints[0]"),
    ("crashes <= table1", "crashes < table1", "tune.constraints[0]"),
    ("trials = 1", "trials = 0", "tune.trials"),
    ("alpha_theta = [0.4, 1.2]", "alpha_theta.x = [0.4, 1.2]", "tune.params.alpha_theta.x"),
    (
        "alpha_theta = [0.4, 1.2]",
        'K_d1 = [0.02, 0.1]\n"K_d1.x" = [0.02, 0.1]',
        "tune.params.K_d1.x",
    ),
    ("alpha_theta = [0.4, 1.2]", "F_max_fraction = [0.5, 1.5]", "F_max_fraction.high"),
    ("throws = 12", "throws = 12\nseed = 3", "tune.validation.seed"),
    ("throws = 12", "throws = 12\nsweep = 'missing.toml'", "tune.validation.sweep"),
    ("[tune]\n", "[tuning]\n", "tune"),
]


@pytest.mark.parametrize(("old", "new", "key"), BAD)
def test_a_bad_tune_table_is_one_clear_error_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, key: str
) -> None:
    f = tune_file(tmp_path, 1)
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    assert main(["tune", str(f), "--out", str(tmp_path / "o"), "--scheduler", "inline"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("flightlog tune: error:") and key in err[0], err[0]
    assert not (tmp_path / "o" / "study.journal").exists()


def test_newcombe_paired_interval_matches_the_published_example() -> None:
    # Fagerland, Lydersen & Laake, "Statistical Analysis of Contingency Tables" (2017),
    # chapter 8, Cavo et al. 2012: 59 both, 6 first only, 16 second only, 80 neither:
    # estimate -0.0621, Newcombe square-and-add 95 % CI -0.1186 to -0.0046
    lo, hi = newcombe_paired(59, 6, 16, 80)
    assert lo == pytest.approx(-0.1186, abs=5e-5) and hi == pytest.approx(-0.0046, abs=5e-5)
    # swapping the two controllers mirrors the interval
    lo2, hi2 = newcombe_paired(59, 16, 6, 80)
    assert (lo2, hi2) == pytest.approx((-hi, -lo))


def _metrics(n: int, k: int, t: float, z: float) -> Metrics:
    return Metrics(n, k, n - k, 0, t, z, {})


def test_one_more_recovered_throw_always_scores_higher() -> None:
    rng = random.Random(0)
    for _ in range(2000):
        n = rng.randint(1, 3000)
        a = _metrics(n, rng.randint(0, n), rng.choice([math.nan, rng.uniform(0, 50)]),
                     rng.choice([math.nan, rng.uniform(0, 20)]))  # fmt: skip
        b = _metrics(n, rng.randint(0, n), rng.choice([math.nan, rng.uniform(0, 50)]),
                     rng.choice([math.nan, rng.uniform(0, 20)]))  # fmt: skip
        if a.recovered != b.recovered:
            assert (score(a) > score(b)) == (a.recovered > b.recovered)
        c = _metrics(n, a.recovered, a.median_recovery_time + rng.uniform(0.01, 5), 1.0)
        d = _metrics(n, a.recovered, a.median_recovery_time, 1.0)
        if math.isfinite(d.median_recovery_time):  # same count and altitude: faster wins
            assert score(d) > score(c) and rank_key(d) < rank_key(c)


def test_outputs_never_destroy_the_inputs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tune_file(tmp_path, 1)
    for argv in (["--out", str(tmp_path), "--force"], ["--out", str(tmp_path), "--resume"]):
        assert main(["tune", str(f), *argv, "--scheduler", "inline"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("flightlog tune: error:"), err
    assert f.read_text().startswith("\nseed = 3")


def test_paired_counts_and_losses_of_a_known_table() -> None:
    from flightlog.tune.validate import losses, paired

    ok, crash = RECOVERED, "crashed before recovery"
    # throws 0-3: both, tuned only, base only, neither; throw 4: base only again
    a = [ok, ok, crash, crash, crash]
    b = [ok, crash, ok, crash, ok]
    rows = [{"throw": i, "contender": c, "outcome": o, "seed": 9.0}
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for c, o in (("tuned", x), ("Table I", y))]  # fmt: skip
    table = pd.DataFrame(rows)
    p = paired(table, "tuned", "Table I")
    assert (p.both, p.only_tuned, p.only_base, p.neither) == (1, 1, 2, 1)
    assert p.margin == pytest.approx(-1 / 5)
    assert list(losses(table, "tuned", "Table I")["throw"]) == [2, 4]


def test_validation_can_draw_from_another_sweep_file(tmp_path: Path) -> None:
    other = tmp_path / "other.toml"
    other.write_text(SWEEP.replace("seed = 3", "seed = 21").replace("[1.8, 3.0]", "[2.8, 3.0]"))
    f = tune_file(tmp_path, 1)
    f.write_text(f.read_text().replace("throws = 12", "throws = 12\nsweep = 'other.toml'"))
    _, tune = load_tune(f)
    assert (tune.validation_seed, tune.validation_sweep) == (21, other.resolve())
    res = run_tune(f, tmp_path / "a", "inline", show_progress=False)
    heights = res.validation["release_height"]
    assert heights.between(2.8, 3.0).all() and set(res.validation["seed"]) == {21.0}
    # its own seed equal to the tuning throws' is refused as well
    other.write_text(SWEEP.replace("[1.8, 3.0]", "[2.8, 3.0]"))
    with pytest.raises(ParameterError, match="tuning throws' seed"):
        load_tune(f)
