"""Monte Carlo sweeps: determinism across backends and chunking, faults, resume, report."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from cli.main import main
from controller.errors import ParameterError
from flightlog.errors import OutputError
from flightlog.sweep.chunk import FAULT_ENV, run_chunk
from flightlog.sweep.load import load_spec
from flightlog.sweep.runner import chunk_path, run_sweep
from flightlog.sweep.spec import draw_throw, parse_spec

SWEEP = """
seed = 11
throws = {throws}
chunk = {chunk}
duration = 3.0
[attitude]
mode = "uniform"
[spin]
x = [-4, 4]
y = [-4, 4]
z = [-8, 8]
[release]
height = [1.2, 2.5]
[sensors]
gyro_noise = [0.0, 0.01]
[airframe]
mass = 0.05
[[compare]]
label = "paper"
[[compare]]
label = "robust"
variant = "robust"
"""


def sweep_file(tmp_path: Path, throws: int = 12, chunk: int = 4, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(SWEEP.format(throws=throws, chunk=chunk))
    return p


def test_draws_depend_only_on_seed_and_index(tmp_path: Path) -> None:
    a = load_spec(sweep_file(tmp_path, chunk=4, name="a.toml"))
    b = load_spec(sweep_file(tmp_path, chunk=5, name="b.toml"))
    assert draw_throw(a, 7) == draw_throw(b, 7)
    assert draw_throw(a, 7) != draw_throw(a, 8)


def test_chunking_does_not_change_the_table(tmp_path: Path) -> None:
    t4 = run_sweep(
        load_spec(sweep_file(tmp_path, chunk=4)), tmp_path / "o4", run_chunk, scheduler="inline"
    )
    t5 = run_sweep(
        load_spec(sweep_file(tmp_path, chunk=5)), tmp_path / "o5", run_chunk, scheduler="inline"
    )
    pd.testing.assert_frame_equal(t4, t5)
    assert len(t4) == 24 and set(t4["contender"]) == {"paper", "robust"}
    assert (tmp_path / "o4" / "results.parquet").is_file()


def test_local_and_dask_cluster_give_identical_tables(tmp_path: Path) -> None:
    from distributed import LocalCluster

    spec = load_spec(sweep_file(tmp_path))
    local = run_sweep(spec, tmp_path / "local", run_chunk, scheduler="inline")
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as cluster:  # fmt: skip
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        remote = run_sweep(spec, tmp_path / "dask", run_chunk, scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(local, remote)


def test_a_dead_worker_costs_only_its_chunk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    marker = tmp_path / "killed"
    monkeypatch.setenv(FAULT_ENV, f"1:{marker}")  # the local cluster's workers inherit it
    spec = load_spec(sweep_file(tmp_path))
    table = run_sweep(spec, tmp_path / "out", run_chunk, workers=2)
    assert marker.is_file()  # a worker did die running chunk 1
    monkeypatch.delenv(FAULT_ENV)
    clean = run_sweep(spec, tmp_path / "clean", run_chunk, scheduler="inline")
    pd.testing.assert_frame_equal(table, clean)


def test_resume_continues_an_interrupted_sweep(tmp_path: Path) -> None:
    path = sweep_file(tmp_path, throws=40, chunk=4)
    out = tmp_path / "out"
    cmd = [
        sys.executable,
        "-m",
        "cli.main",
        "sweep",
        str(path),
        "--out",
        str(out),
        "--workers",
        "1",
    ]
    proc = subprocess.Popen(cmd, cwd=Path(__file__).resolve().parents[2], start_new_session=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list((out / "chunks").glob("*.parquet"))) < 2:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)  # interrupt: the whole process group, workers included
    proc.wait()
    kept = {p: p.stat().st_mtime_ns for p in (out / "chunks").glob("*.parquet")}
    assert 2 <= len(kept) < 10, "the sweep should have been interrupted part-way"
    assert not (out / "results.parquet").exists()
    spec = load_spec(path)
    with pytest.raises(OutputError, match=r"holds this same sweep, .* finished: add --resume"):
        run_sweep(spec, out, run_chunk, scheduler="inline")
    table = run_sweep(spec, out, run_chunk, scheduler="inline", resume=True)
    for p, mtime in kept.items():
        assert p.stat().st_mtime_ns == mtime  # finished chunks were not redone
    fresh = run_sweep(spec, tmp_path / "fresh", run_chunk, scheduler="inline")
    pd.testing.assert_frame_equal(table, fresh)


def test_divergence_is_an_outcome_not_a_crash(tmp_path: Path) -> None:
    text = SWEEP.format(throws=3, chunk=3).replace("z = [-8, 8]", "z = [60, 70]")
    spec = parse_spec(__import__("tomllib").loads(text))
    table = run_chunk(spec, 0)
    assert table["diverged"].all()
    assert table["reason"].str.contains("gyro").all()
    assert not table["recovered"].any()


def test_cli_sweep_writes_table_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = sweep_file(tmp_path, throws=8, chunk=4)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    text = capsys.readouterr().out
    assert "8 throws x 2 contender(s)" in text and "recovered and flew on [%]" in text
    html = (out / "report" / "index.html").read_text()
    assert "data:image/png;base64," in html and "robust" in html
    for name in ("envelope", "outcomes", "recovery_time", "altitude_lost"):
        assert (out / "report" / f"{name}.png").is_file()
        assert (out / "report" / f"{name}.svg").is_file()
    assert chunk_path(out, 1).is_file()


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("colour = 1\n", "colour"),
        ("[spin]\nw = [0, 1]\n", "spin.w"),
        ("[spin]\nx = [2, 1]\n", "spin.x"),
        ("[airframe]\nmass = 2.0\n", "airframe.mass"),
        ("throws = 0\n", "throws"),
        ("[[compare]]\nlabel = 'a'\nvariant = 'warp'\n", "variant"),
    ],
)
def test_bad_sweep_files_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ParameterError) as info:
        load_spec(p)
    assert key in str(info.value)


def test_the_shipped_sweep_file_parses() -> None:
    path = Path(__file__).resolve().parents[2] / "sample_logs" / "sweeps" / "envelope.toml"
    spec = load_spec(path)
    assert spec.throws == 2000 and [c.label for c in spec.contenders] == ["paper", "robust"]
    assert spec.attitude_mode == "uniform" and spec.ranges["release"]["height"] == (1.8, 3.0)
    assert load_spec(path.with_name("variants.toml")).throws == 2000  # the variant decision's


LOCAL_WORKER_SCRIPT = """
import os
import numba  # at the top, as the flightlog command's modules import it: a spawned worker
# runs this file again (as __mp_main__) before the Nanny's environment reaches it
from flightlog.sweep.backend import dask_client

def probe():
    numba.get_num_threads()  # launches numba's threads, as a cached parallel kernel does
    numba.njit(lambda x: x + 1)(1)  # a compilation re-reads NUMBA_* from the environment
    return os.environ["NUMBA_NUM_THREADS"], numba.config.NUMBA_NUM_THREADS

def changed(before, prefix=""):
    keys = set(before) | set(os.environ)
    return sorted(k for k in keys if k.startswith(prefix) and before.get(k) != os.environ.get(k))

if __name__ == "__main__":
    before = dict(os.environ)
    with dask_client(workers=1) as client:
        print(client.submit(probe, pure=False).result())
        print(changed(before))
        client.restart()  # the Nanny spawns a new worker process
        print(client.submit(probe, pure=False).result())
        print(changed(before, "NUMBA_"))
    print(changed(before))
"""


def test_a_local_workers_numba_runs_one_thread_and_the_parent_keeps_its_env(
    tmp_path: Path,
) -> None:
    """A worker re-imports the main script, so numba too, before the Nanny's ``env``
    arrives: numba had 2 threads configured and NUMBA_NUM_THREADS=1 in its environment,
    and a compile after a cached parallel kernel ran raised "Cannot set NUMBA_NUM_THREADS
    to a different value".  The worker's numba must run one thread, also after a restart;
    the process that started the cluster must see no NUMBA_* variable of the workers'
    (its own numba would raise the same), and its environment must be left as it was
    (distributed sets OMP_NUM_THREADS and others in it to spawn the workers)."""
    script = tmp_path / "local_sweep.py"
    script.write_text(LOCAL_WORKER_SCRIPT)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_NUM_THREADS"}
    out = subprocess.run(
        [sys.executable, str(script)], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines() == ["('1', 1)", "[]", "('1', 1)", "[]", "[]"]
