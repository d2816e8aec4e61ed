"""Issue 12, class 7: a sweep file is validated before any work starts.

Each case writes a sweep file that is wrong in one way, runs ``flightlog sweep FILE --out
DIR`` in a fresh interpreter, and checks: exit code, one line naming the file and the key,
no traceback, no Dask worker started (the command ends in seconds, not after a compile and
a worker traceback), ``DIR`` never created (so a corrected rerun is not blocked), the input
unchanged.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from flightlog.sweep.feasible import MAX_HOURS, SIM_RATE
from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot

CASES = [
    ("duration = nan", "duration", "positive number of seconds, got nan"),
    ("duration = inf", "duration", "positive number of seconds, got inf"),
    ("duration = -3.0", "duration", "positive number of seconds"),
    ("[spin]\nx = [nan, 3]", "spin.x", "must be finite"),
    ("[spin]\nz = [-inf, inf]", "spin.z", "must be finite"),
    ("[attitude]\nroll = [0, nan]", "attitude.roll", "must be finite"),
    ("[release]\nheight = [-1.0, 2.0]", "release.height", "must be > 0 m"),
    ("[release]\nheight = 0", "release.height", "must be > 0 m"),
    ("[push]\nduration = [0, 0.3]", "push.duration", "must be > 0 s"),
    ("[push]\nacceleration = -5", "push.acceleration", "must be >= 0 m/s^2"),
    ("[push]\nelevation = [30, 120]", "push.elevation", "within [-90, 90] deg"),
    ("[sensors]\ngyro_noise = [-0.1, 0.1]", "sensors.gyro_noise", "must be >= 0 rad/s"),
    ("[airframe]\nmass = nan", "airframe.mass", "relative spread in [0, 1)"),
    ('scenario = "no-such-throw.toml"', "scenario", "neither a built-in"),
    ('scenario = "typo-test-1"', "scenario", "neither a built-in"),
    ("duration = 0.9", "duration", "ends before the release"),
    (
        "[push]\nacceleration = [20, 40]\nduration = [0.2, 0.4]\n[release]\nheight = [0.5, 2]",
        "release.height",
        "the strongest, longest, steepest push",
    ),
    ("chunk = 1000000000", "chunk", "at most 100000 throws per work unit"),
    ("throws = 100000000000", "throws", "more than half this machine's"),
    ("throws = 5000000\nduration = 1000.0", "throws", f"at most {MAX_HOURS:g} h is accepted"),
]


@pytest.mark.parametrize(
    ("text", "key", "says"), CASES, ids=[c[1] + ":" + c[0][:20] for c in CASES]
)
def test_a_bad_sweep_file_fails_before_any_work(
    tmp_path: Path, text: str, key: str, says: str
) -> None:
    sweep = tmp_path / "bad.toml"
    sweep.write_text(text + "\n")
    out = tmp_path / "sw"
    before = snapshot(tmp_path)
    result = run_cli(["sweep", str(sweep), "--out", str(out), "--workers", "2"], cwd=tmp_path)
    assert_clean_failure(result, names=sweep, reason=says)
    assert f"{sweep}: {key}" in result.lines()[0]
    assert "np.float64" not in result.stderr
    assert not out.exists()
    assert_unchanged(tmp_path, before)


def test_the_refusal_says_how_long_it_would_take(tmp_path: Path) -> None:
    sweep = tmp_path / "long.toml"
    sweep.write_text("throws = 5000000\nduration = 1000.0\n")
    result = run_cli(["sweep", str(sweep), "--out", str(tmp_path / "sw"), "--workers", "2"])
    hours = 5_000_000 * 1000.0 / (SIM_RATE * 2) / 3600
    assert f"would take about {hours:.1f} h on 2 worker(s)" in result.lines()[0]


def test_a_scenario_is_found_next_to_the_sweep_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A relative scenario path means the sweep file's folder (as ``params`` does), and the
    spec carries it absolute, so a worker with another working directory finds it."""
    from flightlog.sweep.load import load_spec

    folder = tmp_path / "study"
    folder.mkdir()
    (folder / "throw.toml").write_text("duration = 20.0\n[hand]\nrelease_height = 1.8\n")
    sweep = folder / "s.toml"
    sweep.write_text('scenario = "throw.toml"\nthrows = 4\n')
    monkeypatch.chdir(tmp_path)
    spec = load_spec(sweep)
    assert spec.scenario == str((folder / "throw.toml").resolve())
    assert spec.source_path == str(sweep)
