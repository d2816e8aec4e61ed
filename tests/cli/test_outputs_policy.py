"""Issue 11 item 3: outputs never destroy, and are checked before any work starts."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from cli.main import main
from flightlog.fileio import MARKER

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


@pytest.fixture
def log(tmp_path: Path) -> Path:
    p = tmp_path / "throw.csv"
    shutil.copy(SAMPLES / "synthetic-throw.csv", p)
    return p


def refused(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    """Exit 2, nothing on stdout (no work done), one error line saying ``needles``."""
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "", out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


def test_force_never_replaces_a_file_with_a_report(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "somefile.txt"
    f.write_text("mine")
    refused(capsys, ["replay", str(log), "--report", str(f), "--force"], "somefile.txt", "a file")
    assert f.read_text() == "mine"


def test_force_never_deletes_foreign_files(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "mine"
    d.mkdir()
    (d / "thesis.tex").write_text("years of work")
    refused(capsys, ["replay", str(log), "--report", str(d), "--force"], "did not write")
    assert (d / "thesis.tex").read_text() == "years of work"
    assert main(["replay", str(log), "--report", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / MARKER).is_file()
    assert main(["replay", str(log), "--report", str(tmp_path / "rep"), "--force"]) == 0


@pytest.mark.parametrize("where", [".", "/", "~", ".."])
def test_special_folders_are_refused(
    where: str, tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    target = str(Path(where).expanduser())
    line = refused(capsys, ["replay", str(log), "--report", target, "--force"])
    assert any(w in line for w in ("current folder", "root folder", "home folder")), line


def test_every_file_output_needs_force_to_replace(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    existing = {name: tmp_path / name for name in ("x.mcap", "t.csv", "t.rrd", "s.csv")}
    for p in existing.values():
        p.write_text("old")
    cases = [
        ["simulate", "paper-test-1", "--out", str(existing["x.mcap"])],
        ["replay", str(log), "--out", str(existing["t.csv"])],
        ["replay", str(log), "--rerun", str(existing["t.rrd"])],
        ["convert", str(log), str(existing["x.mcap"])],
        ["replay", str(tmp_path), "--summary", str(existing["s.csv"])],
    ]
    for argv in cases:
        refused(capsys, argv, "exists (use --force to replace it)")
    assert all(p.read_text() == "old" for p in existing.values())
    assert main(["simulate", "paper-test-1", "--out", str(existing["x.mcap"]), "--force"]) == 0
    assert existing["x.mcap"].read_bytes()[:5] == b"\x89MCAP"


def test_suffix_and_folder_are_checked_before_the_work(
    tmp_path: Path, log: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    refused(capsys, ["replay", str(log), "--out", str(tmp_path / "t.txt")], ".csv or .parquet")
    refused(capsys, ["replay", str(log), "--rerun", str(tmp_path / "x.txt")], ".rrd")
    refused(capsys, ["simulate", "paper-test-1", "--out", str(tmp_path / "x.txt")], "format")
    (tmp_path / "afile").write_text("x")
    refused(
        capsys, ["replay", str(log), "--out", str(tmp_path / "afile" / "t.csv")], "not a folder"
    )
    sweep = tmp_path / "s.toml"
    sweep.write_text('throws = 2\nchunk = 2\nduration = 1.0\nscenario = "paper-test-1"\n')
    other = tmp_path / "other"
    other.mkdir()
    (other / "data.txt").write_text("x")
    refused(capsys, ["sweep", str(sweep), "--out", str(other), "--force"], "did not write")
    assert (other / "data.txt").read_text() == "x"


def test_golden_update_is_a_dry_run_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    d = tmp_path / "g"
    d.mkdir()
    for f in SAMPLES.glob("synthetic-throw*"):
        shutil.copy(f, d / f.name)
    gold = d / "synthetic-throw.golden.parquet"
    before = gold.read_bytes()
    assert main(["golden", "update", str(d), "--variant", "robust"]) == 1
    assert "nothing written: use --force" in capsys.readouterr().err
    assert gold.read_bytes() == before
