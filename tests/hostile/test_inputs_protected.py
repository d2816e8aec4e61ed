"""Issue 12, class 1: no output of any command destroys one of its inputs.

Every path a command reads (the log, ``--mapping`` and the files the map
names, ``--params``, the scenario, the sweep file, a Trace) is protected from
every output (``--report``, ``--out``, ``--rerun``, ``--trace``, ``--summary``
and the ``.json`` sidecar of a CSV Trace), with or without ``--force``.  Each
case runs the real command, then asserts: exit 2, one stderr line naming the
output and the reason, no traceback, and nothing under the folder changed.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot
from tests.hostile.mapped import write_mapped_pair

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


@pytest.fixture
def logs(tmp_path: Path) -> Path:
    """A folder of inputs: an MCAP, a mapped CSV pair with its map, parameters, a sweep file."""
    d = tmp_path / "logs"
    d.mkdir()
    shutil.copy(SAMPLES / "synthetic-throw.csv", d / "throw.csv")
    shutil.copy(SAMPLES / "paper-test-1.mcap", d / "in.mcap")
    write_mapped_pair(d)
    (d / "params.toml").write_text('variant = "robust"\n')
    shutil.copy(SAMPLES / "paper-test-1.toml", d / "scenario.toml")
    (d / "sweep.toml").write_text(
        'throws = 4\nchunk = 4\nduration = 2.0\nscenario = "paper-test-1"\n'
    )
    return d


# (arguments, the output that must be named, what the line must say); {d} is the logs folder
CASES = [
    (["replay", "{d}/in.mcap", "--report", "{d}", "--force"], "logs", "holds the input"),
    (["replay", "{d}/in.mcap", "--report", "."], "", "current folder"),
    (["replay", "{d}/in.mcap", "--out", "{d}/in.mcap", "--force"], "in.mcap", "the input"),
    (["replay", "{d}/throw.csv", "--out", "{d}/throw.csv", "--force"], "throw.csv", "the input"),
    (["replay", "{d}/imu.csv", "--mapping", "{d}/map.toml", "--out", "{d}/height.csv",
      "--force"], "height.csv", "the input"),
    (["replay", "{d}/throw.csv", "--params", "{d}/t.csv.json", "--out", "{d}/t.csv",
      "--force"], "t.csv.json", "the input"),
    (["replay", "{d}/throw.csv", "--params", "{d}/p.rrd", "--rerun", "{d}/p.rrd", "--force"],
     "p.rrd", "the input"),
    (["replay", "{d}/throw.csv", "--report", "{d}/throw.csv", "--force"], "throw.csv", "the input"),
    (["replay", "{d}/throw.csv", "--mapping", "{d}/map.toml", "--report", "{d}", "--force"],
     "logs", "holds the input"),
    (["report", "{d}/t.parquet", "--out", "{d}", "--force"], "logs", "holds the input"),
    (["compare", "{d}/in.mcap", "{d}/throw.csv", "--report", "{d}", "--force"], "logs",
     "holds the input"),
    (["compare", "{d}/throw.csv", "--params-b", "{d}/params.toml", "--report", "{d}",
      "--force"], "logs", "holds the input"),
    (["convert", "{d}/imu.csv", "{d}/height.csv", "--mapping", "{d}/map.toml", "--force"],
     "height.csv", "the input"),
    (["convert", "{d}/in.mcap", "{d}/in.mcap", "--force"], "in.mcap", "the input"),
    (["simulate", "{d}/scenario.csv", "--out", "{d}/x.mcap", "--trace", "{d}/scenario.csv",
      "--force"], "scenario.csv", "the input"),
    (["simulate", "paper-test-1", "--from-log", "{d}/in.mcap", "--out", "{d}/in.mcap",
      "--force"], "in.mcap", "the input"),
    (["simulate", "paper-test-1", "--params", "{d}/params.toml", "--out", "{d}", "--force"],
     "logs", "holds the input"),
    (["sweep", "{d}/sweep.toml", "--out", "{d}", "--force"], "logs", "holds the input"),
    (["replay", "{d}", "--summary", "{d}/throw.csv", "--force"], "throw.csv", "the input"),
]  # fmt: skip


@pytest.mark.parametrize("case", CASES, ids=[" ".join(c[0][:1] + c[0][2:4]) for c in CASES])
def test_no_output_lands_on_an_input(
    case: tuple[list[str], str, str], logs: Path, tmp_path: Path
) -> None:
    argv, name, reason = case
    (logs / "t.csv.json").write_text('variant = "robust"\n')  # a TOML under a sidecar's name
    (logs / "p.rrd").write_text('variant = "robust"\n')
    shutil.copy(logs / "scenario.toml", logs / "scenario.csv")  # a scenario under a CSV's name
    if "{d}/t.parquet" in argv:
        shutil.copy(SAMPLES / "synthetic-throw.golden.parquet", logs / "t.parquet")
    args = [a.format(d=logs) for a in argv]
    before = snapshot(tmp_path)
    result = run_cli(args, cwd=logs if "." in args else tmp_path)
    assert_clean_failure(result, names=name or None, reason=reason or None)
    assert_unchanged(tmp_path, before)


def test_a_hard_link_to_an_input_is_the_input(logs: Path, tmp_path: Path) -> None:
    os.link(logs / "throw.csv", logs / "alias.csv")
    before = snapshot(tmp_path)
    result = run_cli(["replay", logs / "throw.csv", "--out", logs / "alias.csv", "--force"])
    assert_clean_failure(result, names="alias.csv", reason="the input")
    assert_unchanged(tmp_path, before)


def test_the_case_count() -> None:
    """The report quotes this number: the table, and the hard link."""
    assert len(CASES) + 1 == 20
