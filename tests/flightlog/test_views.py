"""Report and rerun recording written together (the second on a thread)."""

from __future__ import annotations

from pathlib import Path

import pytest

from flightlog.errors import FlightlogError
from flightlog.replay import replay
from flightlog.report import Run
from flightlog.report.views import write_views
from flightlog.synthetic import synthetic_throw


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Run:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=200.0).to_csv(path, index=False)
    return Run("paper", replay(path).trace)


def test_both_views(tmp_path: Path, run: Run) -> None:
    views = write_views(run, tmp_path / "rep", tmp_path / "run.rrd")
    assert views == {"report": tmp_path / "rep" / "index.html", "rerun": tmp_path / "run.rrd"}
    assert all(p.is_file() for p in views.values())


def test_one_view(tmp_path: Path, run: Run) -> None:
    assert write_views(run, rerun=tmp_path / "run.rrd") == {"rerun": tmp_path / "run.rrd"}
    assert not (tmp_path / "rep").exists()


def test_a_failing_recording_is_raised_after_the_report(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rerun as rr

    def boom(**_: object) -> object:
        raise RuntimeError("no space left")

    monkeypatch.setattr(rr.Scalars, "columns", boom)
    with pytest.raises((RuntimeError, FlightlogError), match="no space left"):
        write_views(run, tmp_path / "rep", tmp_path / "run.rrd")  # a child's error comes as text
    assert (tmp_path / "rep" / "index.html").is_file()  # each output is atomic on its own
    assert not (tmp_path / "run.rrd").exists()
