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

Every stage and the command are timed by :mod:`_harness`: one warm-up, then the
median of ``--repeat`` runs with min and max (each run writes fresh outputs;
removing the previous ones is not timed).  The recording is timed in a forked
child first (``views``), then in this process (``rerun``): once rerun has run
here, :func:`~flightlog.report.views.write_views` would take its thread path.

Targets (issue 5): under 10 s in all, the controller stage under 1 s.
"""

from __future__ import annotations

import argparse
import itertools
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import _harness as H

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


def fresh(out: Path, stem: str, suffix: str = "") -> tuple[Callable[[], Path], Callable[[], None]]:
    """``(next_path, setup)``: a new output path per call; ``setup`` removes the earlier ones."""
    counter = itertools.count()
    made: list[Path] = []

    def next_path() -> Path:
        made.append(out / f"{stem}-{next(counter)}{suffix}")
        return made[-1]

    def setup() -> None:
        for p in made:
            if p.is_dir():
                shutil.rmtree(p)
            else:
                p.unlink(missing_ok=True)
        made.clear()

    return next_path, setup


def stages(
    path: Path, out: Path, repeat: int, warmup: int
) -> tuple[dict[str, H.Timing], int, int, float]:
    """Time each stage in this process; the times, ticks, figures drawn and .rrd size [MB]."""
    from controller import ControllerInputs, DeploymentController
    from flightlog.align import controller_inputs
    from flightlog.importers import ImportOptions, open_log
    from flightlog.replay import ReplayResult, compare_logged, file_digest
    from flightlog.report import write_report
    from flightlog.report.rerun_export import export_rerun
    from flightlog.report.sources import replay_run
    from flightlog.report.views import write_views

    def timed(
        name: str, fn: Callable[[], object], setup: Callable[[], None] | None = None
    ) -> H.Timing:
        return H.measure(fn, name=name, repeat=repeat, warmup=warmup, setup=setup)

    times: dict[str, H.Timing] = {}
    times["import"] = timed("import", lambda: open_log(path, ImportOptions(progress=False)))
    log = open_log(path, ImportOptions(progress=False))
    times["align"] = timed("align", lambda: controller_inputs(log))
    inputs, alignment = controller_inputs(log)
    warm = ControllerInputs.from_arrays(
        [0.0, 0.001], [[0, 0, 9.81]] * 2, [[0, 0, 0]] * 2, [[1, 0, 0, 0]] * 2
    )
    DeploymentController().run(warm)  # compile (or load the cache) before timing
    times["controller"] = timed("controller", lambda: DeploymentController().run(inputs))
    trace = DeploymentController().run(inputs)
    trace.metadata.update({"source": str(path), "format": log.metadata.format, "mode": "open-loop"})

    def digest() -> ReplayResult:
        trace.metadata["source_sha256"] = file_digest(path)
        return ReplayResult(trace, log, inputs, alignment, compare_logged(trace, log))

    times["hash"] = timed("hash", digest)
    run = replay_run(digest())
    report_dir, clear_reports = fresh(out, "report")
    times["figures"] = timed("figures", lambda: write_report([run], report_dir()), clear_reports)
    clear_reports()
    report = write_report([run], out / "report")
    views_dir, clear_views = fresh(out, "views")
    rrd_path, clear_rrds = fresh(out, "views", ".rrd")

    def both_views() -> None:
        write_views(run, views_dir(), rrd_path())

    def clear_both() -> None:
        clear_views()
        clear_rrds()

    # before rerun runs in this process: the command forks for the recording too
    times["overlapped"] = timed("overlapped", both_views, clear_both)
    clear_both()
    rerun_file, clear_rerun = fresh(out, "rerun", ".rrd")
    times["rerun"] = timed("rerun", lambda: export_rerun(trace, rerun_file()), clear_rerun)
    clear_rerun()
    export_rerun(trace, out / "run.rrd")
    drawn = sum(1 for f in report.figures if f.skipped is None)
    return times, len(trace), drawn, (out / "run.rrd").stat().st_size / 1e6


def command(path: Path, out: Path, repeat: int, warmup: int) -> H.Timing:
    """``flightlog replay LOG --report DIR --rerun FILE`` in a fresh process, wall time [s]."""
    exe = Path(sys.executable).with_name("flightlog")
    base = [str(exe)] if exe.is_file() else [sys.executable, "-m", "cli.main"]
    report_dir, clear_reports = fresh(out, "cli")
    rrd_file, clear_rrds = fresh(out, "cli", ".rrd")

    def once() -> None:
        cmd = [*base, "replay", str(path), "--report", str(report_dir()), "--rerun"]
        subprocess.run([*cmd, str(rrd_file())], check=True, stdout=subprocess.DEVNULL, cwd=REPO)

    def setup() -> None:
        clear_reports()
        clear_rrds()

    return H.measure(once, name="command", repeat=repeat, warmup=warmup, setup=setup)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="IMU rate [Hz]")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--keep", type=Path, help="keep the log, report and .rrd in this directory")
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="flightlog-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        with H.session("end-to-end replay with --report and --rerun (bench_replay.py)"):
            report(work, args)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


def report(work: Path, args: argparse.Namespace) -> None:
    """Make the log, time the stages and the command, print the table."""
    t0 = time.perf_counter()
    path, note = make_log(work, args.minutes, args.rate)
    print(
        f"input: {args.minutes:g} min at {args.rate:g} Hz, {note}; "
        f"made in {time.perf_counter() - t0:.1f} s (not timed below)"
    )
    times, ticks, drawn, rrd = stages(path, work, args.repeat, args.warmup)
    wall = command(path, work, args.repeat, args.warmup)
    overlapped = times.pop("overlapped")
    total = sum(t.median for t in times.values())
    print(f"\nmedian of {args.repeat} runs after {args.warmup} warm-up, [min - max] beside it")
    print(f"{'stage':<12}{'median s':>10}{'min-max s':>15}   notes")
    print("-" * 78)
    notes = {
        "import": f"open_log, {path.suffix[1:]}",
        "align": "onto the controller clock (ticks on IMU samples)",
        "controller": f"{ticks} ticks, {ticks / times['controller'].median / 1e6:.1f} M ticks/s "
        f"(target < {TARGET_CONTROLLER:g} s)",
        "hash": "SHA-256 of the input, logged-output comparison",
        "figures": f"{drawn} figures x PNG+SVG, index.html",
        "rerun": f"columnar send_columns, {rrd:.0f} MB .rrd",
    }

    def row(name: str, t: H.Timing, note: str) -> None:
        print(f"{name:<12}{t.median:>10.2f}{f'{t.min:.2f}-{t.max:.2f}':>15}   {note}")

    for name, t in times.items():
        row(name, t, notes[name])
    print("-" * 78)
    print(f"{'stages':<12}{total:>10.2f}{'':>15}   in-process sum of medians")
    sequential = times["figures"].median + times["rerun"].median
    row("views", overlapped, f"figures and rerun together, as the command writes them "
        f"(sequential: {sequential:.2f})")  # fmt: skip
    row("command", wall, f"fresh 'flightlog replay ... --report --rerun' "
        f"(target < {TARGET_TOTAL:g} s)")  # fmt: skip
    ok = wall.median < TARGET_TOTAL and times["controller"].median < TARGET_CONTROLLER
    print(f"\ntargets {'met' if ok else 'NOT met'} (medians)")
    if args.keep:
        print(f"kept in {work}")


if __name__ == "__main__":
    main()
