"""End-to-end ``flightlog replay`` of a 10-minute 1 kHz log with ``--report`` and ``--rerun``.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_replay.py [--minutes 10] [--rate 1000] [--keep DIR]

The log is :func:`flightlog.synthetic.synthetic_session` (throws back to back
with sensor noise, IMU and attitude streams) written as MCAP with the
project's writer (:func:`flightlog.writers.write_log`); when that writer is
missing or fails the benchmark falls back to the canonical CSV and says so.

Two measurements:

* in-process, stage by stage, the same calls the command makes: import
  (``open_log``), align (onto the controller clock), controller (the compiled
  run), hash (SHA-256 of the input, recorded in the Trace), figures
  (``write_report``: PNG + SVG + ``index.html``), rerun (``export_rerun``),
  then figures and rerun together as the command writes them
  (:func:`flightlog.report.views.write_views`, the recording on a second thread);
* the command itself in a fresh process,
  ``flightlog replay LOG --report DIR --rerun FILE.rrd``, wall time including
  interpreter start, imports and loading the compiled-code cache.

Targets (issue 5): under 10 s in all, the controller stage under 1 s.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TARGET_TOTAL = 10.0
TARGET_CONTROLLER = 1.0


def make_log(directory: Path, minutes: float, rate: float) -> tuple[Path, str]:
    """Write the synthetic session; returns the path and a note on the format used."""
    from flightlog.synthetic import synthetic_session
    from flightlog.types import FlightLog, LogMetadata, make_stream

    df = synthetic_session(minutes * 60.0, rate)
    try:
        from flightlog.writers import write_log
    except ImportError as err:
        note = f"MCAP writer not available ({err}); fell back to CSV"
    else:
        t = df["t"].to_numpy()
        imu = make_stream(
            t, **{c: df[c].to_numpy() for c in df.columns if c[:4] in ("acc_", "gyro")}
        )
        att = make_stream(t, **{c: df[c].to_numpy() for c in ("q_w", "q_x", "q_y", "q_z")})
        log = FlightLog(
            {"imu": imu, "attitude": att}, LogMetadata(source="synthetic", format="synthetic")
        )
        path = directory / "session.mcap"
        try:
            write_log(log, path)
            return path, f"MCAP ({path.stat().st_size / 1e6:.1f} MB, written by flightlog.writers)"
        except Exception as err:  # a writer in progress: say so, use CSV
            note = f"MCAP writer failed ({type(err).__name__}: {err}); fell back to CSV"
    path = directory / "session.csv"
    df.to_csv(path, index=False)
    return path, note + f" ({path.stat().st_size / 1e6:.1f} MB)"


def stages(path: Path, out: Path) -> tuple[dict[str, float], int, int]:
    """Time each stage in this process; returns the times [s], ticks and figures drawn."""
    from controller import ControllerInputs, DeploymentController
    from flightlog.align import controller_inputs
    from flightlog.importers import ImportOptions, open_log
    from flightlog.replay import ReplayResult, compare_logged, file_digest
    from flightlog.report import write_report
    from flightlog.report.rerun_export import export_rerun
    from flightlog.report.sources import replay_run
    from flightlog.report.views import write_views

    times: dict[str, float] = {}
    t0 = time.perf_counter()
    log = open_log(path, ImportOptions(progress=False))
    times["import"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    inputs, alignment = controller_inputs(log)
    times["align"] = time.perf_counter() - t0
    warm = ControllerInputs.from_arrays(
        [0.0, 0.001], [[0, 0, 9.81]] * 2, [[0, 0, 0]] * 2, [[1, 0, 0, 0]] * 2
    )
    DeploymentController().run(warm)  # load the compiled code before timing
    t0 = time.perf_counter()
    trace = DeploymentController().run(inputs)
    times["controller"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    trace.metadata.update({"source": str(path), "format": log.metadata.format, "mode": "open-loop"})
    trace.metadata["source_sha256"] = file_digest(path)
    result = ReplayResult(trace, log, inputs, alignment, compare_logged(trace, log))
    times["hash"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    report = write_report([replay_run(result)], out / "report", force=True)
    times["figures"] = time.perf_counter() - t0
    t0 = time.perf_counter()  # before rerun runs here: the command forks for it too
    write_views(replay_run(result), out / "report-2", out / "run-2.rrd", force=True)
    times["overlapped"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    export_rerun(trace, out / "run.rrd")
    times["rerun"] = time.perf_counter() - t0
    drawn = sum(1 for f in report.figures if f.skipped is None)
    return times, len(trace), drawn


def command(path: Path, out: Path) -> float:
    """Wall time [s] of ``flightlog replay LOG --report DIR --rerun FILE`` in a fresh process."""
    exe = Path(sys.executable).with_name("flightlog")
    cmd = [str(exe)] if exe.is_file() else [sys.executable, "-m", "cli.main"]
    cmd += ["replay", str(path), "--report", str(out / "cli-report"), "--force"]
    cmd += ["--rerun", str(out / "cli.rrd")]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=REPO)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="IMU rate [Hz]")
    ap.add_argument("--keep", type=Path, help="keep the log, report and .rrd in this directory")
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="flightlog-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        t0 = time.perf_counter()
        path, note = make_log(work, args.minutes, args.rate)
        print(
            f"input: {args.minutes:g} min at {args.rate:g} Hz, {note}; "
            f"made in {time.perf_counter() - t0:.1f} s (not timed below)"
        )
        times, ticks, drawn = stages(path, work)
        wall = command(path, work)
        rrd = (work / "run.rrd").stat().st_size / 1e6
        overlapped = times.pop("overlapped")
        total = sum(times.values())
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        print(f"machine: {os.cpu_count()} cores, 1-min load average {load:.2f} after the runs")
        print()
        print(f"{'stage':<12}{'time [s]':>10}   notes")
        print("-" * 64)
        notes = {
            "import": f"open_log, {path.suffix[1:]}",
            "align": "onto the controller clock (ticks on IMU samples)",
            "controller": f"{ticks} ticks, {ticks / times['controller'] / 1e6:.1f} M ticks/s "
            f"(target < {TARGET_CONTROLLER:g} s)",
            "hash": "SHA-256 of the input, logged-output comparison",
            "figures": f"{drawn} figures x PNG+SVG, index.html",
            "rerun": f"columnar send_columns, {rrd:.0f} MB .rrd",
        }
        for name, secs in times.items():
            print(f"{name:<12}{secs:>10.2f}   {notes[name]}")
        print("-" * 64)
        print(f"{'stages':<12}{total:>10.2f}   in-process sum")
        print(
            f"{'views':<12}{overlapped:>10.2f}   figures and rerun together, as the command "
            f"writes them (sequential: {times['figures'] + times['rerun']:.2f})"
        )
        print(
            f"{'command':<12}{wall:>10.2f}   fresh 'flightlog replay ... --report --rerun' "
            f"(target < {TARGET_TOTAL:g} s)"
        )
        ok = wall < TARGET_TOTAL and times["controller"] < TARGET_CONTROLLER
        print(f"\ntargets {'met' if ok else 'NOT met'}")
        if args.keep:
            print(f"kept in {work}")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
