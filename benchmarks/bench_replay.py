"""End-to-end ``flightlog replay`` of a 10-minute 1 kHz log with ``--report`` and ``--rerun``.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_replay.py [--minutes 10] [--rate 1000] [--keep DIR]
        [--repeat 3] [--warmup 1] [--baseline REV]

The log is :func:`flightlog.log.synthetic.synthetic_session` (throws back to back
with sensor noise, IMU and attitude streams) written as MCAP with the
project's writer (:func:`flightlog.writers.write_log`); when that writer is
missing or fails the benchmark falls back to the canonical CSV and says so.

Previous and now (issue 16): every row is measured on this tree and, in its own
process, on a baseline revision (:mod:`_baseline`; ``--baseline REV``, default the
merge-base with main), their repeats interleaved, printed one above the other:

* in-process stages, the same calls the command makes: ``replay`` (import, align,
  controller, hash: :func:`flightlog.run.replay.replay`), ``controller`` (the compiled
  run alone), ``figures`` (``write_report``: PNG + SVG + ``index.html`` +
  ``interactive.html``), ``rerun`` (``export_rerun``, in a forked child so that
  rerun's runtime never starts in the measuring process), ``views`` (figures and
  rerun together, as the command writes them: :func:`flightlog.report.views.write_views`);
* ``imports`` and ``help``, fresh processes: the modules the command imports before it
  reads the log (``cli.main``'s parser, :mod:`flightlog.run.replay`,
  :mod:`flightlog.report.views`), and ``flightlog --help`` (issue 27: the parser loads
  no report, bokeh, rerun, dask or pandas);
* the command itself in a fresh process, ``python -m cli.main replay LOG --report
  DIR --rerun FILE.rrd`` on that tree, wall time including interpreter start,
  imports and loading the compiled-code cache (warm after the warm-up).

Every figure is :mod:`_harness`'s: ``--warmup`` untimed calls, then the median of
``--repeat`` timed calls with min and max; each call writes fresh outputs (the
previous call's are removed first, inside the timing: an unlink, milliseconds).

Target (issue 16, again issue 27): the command in 4 s or less (issue 5's was 10 s).

At the end, the breakdown (issue 27): every stage's median now beside the figures
recorded on main ``9512b50`` when issue 27 was filed (:data:`RECORDED`, printed as
"recorded", not measured in this run), and the CPU time of the command.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import multiprocessing as mp
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import _baseline as B
import _harness as H  # first: it points numba's cache at a temporary folder

ROOT = B.use_code_root()  # this tree, or the baseline's export inside its child process

TARGET_TOTAL = 4.0

RECORDED = {
    "replay": 2.7,
    "controller": 0.07,
    "figures": 4.9,
    "rerun": 3.5,
    "views": 9.4,
    "imports": 3.0,
    "readme": 9.5,
    "command": 14.5,
}
"""Wall seconds on main ``9512b50`` (issue 27's table, 2-core machine, idle): a recorded
baseline, printed beside this run's medians; the command's CPU time then was 20 s.
``readme``: 8-11 s in the issue, its middle here."""
RECORDED_COMMAND_CPU = 20.0


def make_log(directory: Path, minutes: float, rate: float) -> tuple[Path, str]:
    """Write the synthetic session; returns the path and a note on the format used."""
    from flightlog.log.synthetic import synthetic_session
    from flightlog.log.types import FlightLog, LogMetadata, make_stream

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


def _outputs(stem: str) -> Callable[[], Path]:
    """A new output path per call in a temporary folder; the previous call's is removed."""
    where = Path(tempfile.mkdtemp(prefix=f"flightlog-bench-{stem}-"))
    counter = itertools.count()
    made: list[Path] = []

    def next_path() -> Path:
        for p in made:
            shutil.rmtree(p, ignore_errors=True)
            Path(f"{p}.rrd").unlink(missing_ok=True)
        made[:] = [where / f"{stem}-{next(counter)}"]
        return made[0]

    return next_path


_RESULTS: dict[str, Any] = {}


def _replayed(log: str) -> Any:
    """The log replayed once per process (``ReplayResult``), for the output stages."""
    if log not in _RESULTS:
        from flightlog.run.replay import replay

        _RESULTS[log] = replay(log)
    return _RESULTS[log]


def _cpu_noted(stage: str, fn: Callable[[], object]) -> Callable[[], object]:
    """``fn``, printing to stderr the CPU time it took: this process's threads plus the
    children it waited for (forked workers, the command's process tree).

    On a machine shared with other work the wall time measures the load as much as
    the code; CPU time is the steadier figure.  Printed by both sides (the baseline's
    child prints to stderr too), one line per call, warm-up calls included.
    """
    side = "previous" if os.environ.get(B.TREE_ENV) else "now"

    def once() -> object:
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        c0 = time.process_time()
        out = fn()
        own = time.process_time() - c0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        kids = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        print(f"  cpu {side:>8} {stage:<10} {own + kids:7.2f} s (this process {own:.2f}, "
              f"children {kids:.2f})", file=sys.stderr, flush=True)  # fmt: skip
        return out

    return once


def _forked(fn: Callable[[Path], object], out: Callable[[], Path]) -> Callable[[], object]:
    """``fn(out())`` in a forked child, waited for (rerun's runtime stays out of this
    process); the output path is chosen here, so each call gets a new one."""

    def once() -> None:
        proc = mp.get_context("fork").Process(target=fn, args=(out(),))
        proc.start()
        proc.join()
        if proc.exitcode != 0:
            raise RuntimeError(f"forked stage failed with exit code {proc.exitcode}")

    return once


def case_stage(log: str, stage: str) -> tuple[Callable[[], object], float | None]:
    """One stage of the replay on this process's tree (see the module docstring)."""
    from controller import DeploymentController
    from flightlog.report import write_report
    from flightlog.report.rerun_export import export_rerun
    from flightlog.report.sources import replay_run
    from flightlog.report.views import write_views
    from flightlog.run.replay import replay

    if stage in ("figures", "views"):
        # bokeh imported here, untimed, as the previous tree's flightlog.report did: since
        # the interactive page's writer imports it itself (off the command's serial path),
        # every call's forked writer would otherwise import it again, which a fresh command
        # does once (its cost is in the command row)
        import flightlog.report.interactive.render  # noqa: F401
    if stage == "replay":
        return _cpu_noted(stage, lambda: replay(log)), None
    result = _replayed(log)
    if stage == "controller":
        inputs = result.inputs
        return _cpu_noted(stage, lambda: DeploymentController().run(inputs)), float(len(inputs))
    out = _outputs(stage)

    def fresh_run() -> Any:  # a new Trace each call: nothing computed by an earlier call
        again = DeploymentController().run(result.inputs)
        again = dataclasses.replace(again, events=result.trace.events,
                                    metadata=result.trace.metadata)  # fmt: skip
        return replay_run(dataclasses.replace(result, trace=again))

    if stage == "figures":
        return _cpu_noted(stage, lambda: write_report([fresh_run()], out())), None
    if stage == "rerun":
        rerun = _forked(lambda p: export_rerun(fresh_run().trace, f"{p}.rrd"), out)
        return _cpu_noted(stage, rerun), None
    if stage == "views":
        views = _forked(lambda p: write_views(fresh_run(), p, Path(f"{p}.rrd")), out)
        return _cpu_noted(stage, views), None
    raise ValueError(f"no stage {stage!r}")


def _fresh(stage: str, argv: list[str]) -> tuple[Callable[[], object], None]:
    """``python ARGV`` in a fresh process on this process's tree (stdout discarded)."""
    root = B.code_root()
    env = {**os.environ, "PYTHONPATH": str(root)}

    def once() -> None:
        subprocess.run([sys.executable, *argv], check=True, stdout=subprocess.DEVNULL, cwd=root,
                       env=env)  # fmt: skip

    return _cpu_noted(stage, once), None


IMPORTS = (
    "from cli.main import build_parser; build_parser(); "
    "import flightlog.run.replay, flightlog.report.views"
)


def case_imports() -> tuple[Callable[[], object], None]:
    """What the command imports before it reads the log, in a fresh process."""
    return _fresh("imports", ["-c", IMPORTS])


def case_help() -> tuple[Callable[[], object], None]:
    """``python -m cli.main --help`` in a fresh process."""
    return _fresh("help", ["-m", "cli.main", "--help"])


README_SAMPLE = "sample_logs/paper-test-1.mcap"


def case_readme() -> tuple[Callable[[], object], None]:
    """The README's ``flightlog replay sample_logs/paper-test-1.mcap --report DIR --force``."""
    out = _outputs("readme")

    def once() -> None:
        _fresh("readme", ["-m", "cli.main", "replay", README_SAMPLE, "--report", str(out()),
                          "--force"])[0]()  # fmt: skip

    return once, None


def case_command(log: str) -> tuple[Callable[[], object], None]:
    """``python -m cli.main replay LOG --report DIR --rerun FILE.rrd`` on this tree."""
    root = B.code_root()
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = _outputs("cli")

    def once() -> None:
        path = out()
        cmd = [sys.executable, "-m", "cli.main", "replay", log, "--report", str(path),
               "--rerun", f"{path}.rrd"]  # fmt: skip
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, cwd=root, env=env)

    return _cpu_noted("command", once), None


STAGES = "help,imports,readme,replay,controller,figures,rerun,views,command"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="IMU rate [Hz]")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--keep", type=Path, help="keep the log in this directory")
    ap.add_argument("--stages", default=STAGES, help="comma-separated rows to measure")
    B.add_argument(ap)
    args = ap.parse_args()

    work = args.keep or Path(tempfile.mkdtemp(prefix="flightlog-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    try:
        with H.session("end-to-end replay with --report and --rerun (bench_replay.py)"):
            report(work, args)
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


NOTES = {
    "replay": "open_log + align + controller + SHA-256 (flightlog.run.replay.replay)",
    "controller": "DeploymentController().run, fresh Trace",
    "figures": "write_report as the command calls it: figures (now PNG; previous PNG+SVG), "
    "index.html, interactive.html",
    "rerun": "export_rerun (forked child)",
    "views": "write_views: figures and rerun together, as the command writes them",
    "command": "fresh 'python -m cli.main replay LOG --report DIR --rerun FILE.rrd'",
    "imports": "fresh process: the parser, flightlog.run.replay, flightlog.report.views",
    "help": "fresh 'python -m cli.main --help'",
    "readme": f"the README's fresh 'flightlog replay {README_SAMPLE} --report DIR --force' "
    "(target <= 3 s)",
}


def report(work: Path, args: argparse.Namespace) -> None:
    """Make the log, time the stages and the command on both trees, print the tables."""
    t0 = time.perf_counter()
    path, note = make_log(work, args.minutes, args.rate)
    print(
        f"input: {args.minutes:g} min at {args.rate:g} Hz, {note}; "
        f"made in {time.perf_counter() - t0:.1f} s (not timed below)"
    )
    base = B.start(args, "bench_replay")
    print(f"median of {args.repeat} runs after {args.warmup} warm-up, previous and now "
          "interleaved, [min - max] beside it")  # fmt: skip
    rows: dict[str, list[H.Timing]] = {}
    for stage in args.stages.split(","):
        if stage == "command":
            case: Any = (stage, case_command, {"log": str(path)})
        elif stage in ("imports", "help", "readme"):
            case = (stage, globals()[f"case_{stage}"], {})
        else:
            case = (stage, case_stage, {"log": str(path), "stage": stage})
        rows[stage] = B.compare([case], base, repeat=args.repeat, warmup=args.warmup,
                                unit="ticks")[stage]  # fmt: skip
        H.print_comparison(rows[stage], baseline="previous", title=f"\n{stage}: {NOTES[stage]}")
    print_breakdown(rows)
    if "command" in rows:
        wall = rows["command"][-1]
        verdict = "met" if wall.median <= TARGET_TOTAL else "NOT met"
        print(f"\ntarget: the command in <= {TARGET_TOTAL:g} s: {verdict} "
              f"(median {wall.median:.2f} s)")  # fmt: skip
    if args.keep:
        print(f"kept in {work}")


def print_breakdown(rows: dict[str, list[H.Timing]]) -> None:
    """Each stage's median now (and previous, when measured) beside :data:`RECORDED`."""
    print("\nbreakdown, wall seconds (median); 'recorded': main 9512b50 in issue 27's table, "
          "not measured in this run")  # fmt: skip
    print(f"{'stage':<12}{'recorded':>10}{'previous':>10}{'now':>8}")
    for stage, timings in rows.items():
        now = timings[-1].median
        prev = f"{timings[0].median:10.2f}" if len(timings) > 1 else f"{'-':>10}"
        rec = f"{RECORDED[stage]:10.2f}" if stage in RECORDED else f"{'-':>10}"
        print(f"{stage:<12}{rec}{prev}{now:8.2f}")
    print(f"(the command's CPU time, recorded: {RECORDED_COMMAND_CPU:g} s; this run's: the "
          "'cpu ... command' lines on stderr)")  # fmt: skip


if __name__ == "__main__":
    main()
