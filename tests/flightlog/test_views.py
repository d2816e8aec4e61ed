"""Report and rerun recording written together: the fork path and the thread path.

:func:`flightlog.report.views.write_views` writes the recording in a forked child
when this process has not started rerun yet (what ``flightlog replay --report
--rerun`` does in a fresh process), and on a thread otherwise.  Each path is run
and the test asserts which one wrote the recording: a spy wrapped around
``export_rerun`` notes the process id and thread it ran in.  The fork path is
run in a fresh interpreter (this one has rerun loaded by other tests), through
the command line itself.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest
import rerun  # noqa: F401  (rerun's runtime is up in this process: the thread path)

from flightlog.errors import OutputError
from flightlog.log.synthetic import synthetic_throw
from flightlog.report import Run
from flightlog.report import views as views_mod
from flightlog.report.views import write_views
from flightlog.run.replay import replay

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=200.0).to_csv(path, index=False)
    return path


@pytest.fixture(scope="module")
def run(log: Path) -> Run:
    return Run("paper", replay(log).trace)


def _spy(monkeypatch: pytest.MonkeyPatch, fail: bool = False) -> list[tuple[int, str]]:
    """Wrap ``export_rerun`` in ``views``; returns the (pid, thread name) of each call."""
    calls: list[tuple[int, str]] = []
    real = views_mod.export_rerun

    def spy(*args: object, **kwargs: object) -> Path:
        calls.append((os.getpid(), threading.current_thread().name))
        if fail:
            raise RuntimeError("no space left")
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(views_mod, "export_rerun", spy)
    return calls


def test_thread_path_once_rerun_runs_here(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert "rerun_bindings" in sys.modules and not views_mod._can_fork()
    calls = _spy(monkeypatch)
    views = write_views(run, tmp_path / "rep", tmp_path / "run.rrd")
    assert views == {"report": tmp_path / "rep" / "index.html", "rerun": tmp_path / "run.rrd"}
    assert all(p.is_file() for p in views.values())
    assert len(calls) == 1
    pid, thread = calls[0]
    assert pid == os.getpid() and thread != threading.main_thread().name  # a thread, here


def test_one_view_is_written_in_this_thread(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = _spy(monkeypatch)
    assert write_views(run, rerun=tmp_path / "run.rrd") == {"rerun": tmp_path / "run.rrd"}
    assert (tmp_path / "run.rrd").is_file() and not (tmp_path / "rep").exists()
    assert calls == [(os.getpid(), threading.main_thread().name)]


@pytest.mark.parametrize("report", [True, False], ids=["thread", "in-process"])
def test_a_failing_recording_is_an_output_error(
    tmp_path: Path, run: Run, monkeypatch: pytest.MonkeyPatch, report: bool
) -> None:
    _spy(monkeypatch, fail=True)
    rep = tmp_path / "rep" if report else None
    with pytest.raises(OutputError, match="no space left") as info:
        write_views(run, rep, tmp_path / "run.rrd")
    assert info.value.path == str(tmp_path / "run.rrd")
    if report:
        assert (tmp_path / "rep" / "index.html").is_file()  # each output is atomic on its own
    assert not (tmp_path / "run.rrd").exists()


# The command line in a fresh interpreter, with the spy installed before it runs.
FRESH = textwrap.dedent(
    """
    import json, os, sys, threading
    from pathlib import Path
    from flightlog.report import views
    log, rep, rrd, fail = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4] == "1"
    notes = Path(rrd + ".calls")
    real = views.export_rerun

    def spy(*args, **kwargs):
        with notes.open("a") as fh:  # written by whichever process runs the recording
            fh.write(json.dumps([os.getpid(), threading.current_thread().name]) + "\\n")
        if fail:
            raise RuntimeError("no space left")
        return real(*args, **kwargs)

    views.export_rerun = spy
    can_fork = views._can_fork()
    from cli.main import main
    code = main(["replay", log, "--report", rep, "--rerun", rrd])
    print(json.dumps({"code": code, "pid": os.getpid(), "can_fork": can_fork,
                      "rerun_here": "rerun_bindings" in sys.modules}))
    """
)


def _fresh(log: Path, tmp_path: Path, fail: bool) -> tuple[dict[str, object], list[list[object]]]:
    rrd = tmp_path / "run.rrd"
    proc = subprocess.run(
        [
            sys.executable,
            "-c",
            FRESH,
            str(log),
            str(tmp_path / "rep"),
            str(rrd),
            "1" if fail else "0",
        ],
        capture_output=True,
        text=True,
        cwd=REPO,
        timeout=300,
    )
    assert proc.stdout.strip(), proc.stderr
    result: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    result["stderr"] = proc.stderr
    calls = [json.loads(line) for line in Path(f"{rrd}.calls").read_text().splitlines()]
    return result, calls


def test_fork_path_the_command_takes(tmp_path: Path, log: Path) -> None:
    result, calls = _fresh(log, tmp_path, fail=False)
    assert result["code"] == 0, result["stderr"]
    assert result["can_fork"] is True and result["rerun_here"] is False
    assert len(calls) == 1
    pid, thread = calls[0]
    assert pid != result["pid"] and thread == "MainThread"  # a forked child wrote it
    assert (tmp_path / "rep" / "index.html").is_file() and (tmp_path / "run.rrd").is_file()
    from rerun.chunk import RrdReader

    entities = {c.entity_path for c in RrdReader(tmp_path / "run.rrd").store().stream()}
    assert "/world/vehicle" in entities


def test_fork_path_failure_is_one_clean_line(tmp_path: Path, log: Path) -> None:
    result, calls = _fresh(log, tmp_path, fail=True)
    assert len(calls) == 1 and calls[0][0] != result["pid"]  # it did fail in the child
    assert result["code"] != 0
    stderr = str(result["stderr"])
    err = [line for line in stderr.splitlines() if not line.startswith("warning:")]
    assert len(err) == 1 and "Traceback" not in stderr, stderr
    assert f"{tmp_path / 'run.rrd'}: rerun recording not written" in err[0]
    assert "RuntimeError: no space left" in err[0]
    assert (tmp_path / "rep" / "index.html").is_file() and not (tmp_path / "run.rrd").exists()
