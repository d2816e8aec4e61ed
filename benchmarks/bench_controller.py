"""Controller throughput: ``run`` over a synthetic hour at 1 kHz vs the ``step`` loop.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_controller.py [--hours 1.0] [--step-samples 100000]
        [--repeat 3] [--warmup 1] [--compile-repeat 1] [--baseline REV]

The series is :func:`flightlog.log.synthetic.synthetic_session`: throws back to back
(ground, push, tumbling free fall, recovery, hover) with sensor noise, so every
branch of the controller is exercised.  Target (issue 16): the hour (3.6 M
samples) in 0.45 s on one core, a fresh Trace included, i.e. >= 8 M samples/s
(issue 2's was 3.6 M).

Previous and now (issue 16): every row is measured on this tree and, in its own
process, on a baseline revision (:mod:`_baseline`; ``--baseline REV``, default the
merge-base with main), their repeats interleaved, printed one above the other with
the ratio; the compile times are printed for both trees.  Besides wall time, each
``run`` row's process CPU time is printed (on a machine shared with other work the
wall time measures the load as much as the code).

Timing is :mod:`_harness`'s: one warm-up call, then the median of ``--repeat``
calls with min and max; compile times are first calls in fresh processes, each
cold one with its own empty numba cache.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import _baseline as B
import _harness as H  # first: it points numba's cache at a temporary folder
import numpy as np

ROOT = B.use_code_root()  # this tree, or the baseline's export inside its child process

COMPILE = (
    "import time; t=time.perf_counter();"
    "from controller import DeploymentController;"
    "c=DeploymentController(); c.step(0.0,(0,0,9.81),(0,0,0),(1,0,0,0));"
    "import numpy as np; from controller import ControllerInputs;"
    "c.run(ControllerInputs.from_arrays([1.0],[[0,0,9.81]],[[0,0,0]],[[1,0,0,0]]));"
    "print(time.perf_counter()-t)"
)


def first_call(env: dict[str, str], root: Path) -> float:
    """Import plus the first ``step`` and ``run`` in a fresh process on tree ``root`` [s]."""
    env = {**env, "PYTHONPATH": str(root)}
    out = subprocess.check_output([sys.executable, "-c", COMPILE], env=env, cwd=root)
    return float(out.decode())


def compile_times(repeat: int, root: Path) -> tuple[H.Timing, H.Timing]:
    """(cold: an empty cache each time, warm: the next process finding that cache)."""
    cold, warm = [], []
    for _ in range(repeat):
        with H.scratch_cache() as env:
            cold.append(first_call(env, root))
            warm.append(first_call(env, root))
    return H.from_times("empty cache", cold), H.from_times("with cache", warm)


_INPUTS: dict[float, Any] = {}


def _inputs(hours: float) -> Any:
    """The synthetic session of ``hours`` as ControllerInputs (made once per process)."""
    if hours not in _INPUTS:
        from controller import ControllerInputs
        from flightlog.log.synthetic import synthetic_session

        df = synthetic_session(hours * 3600.0, rate=1000.0)
        _INPUTS[hours] = ControllerInputs.from_arrays(
            df["t"].to_numpy(),
            df[["acc_x", "acc_y", "acc_z"]].to_numpy(),
            df[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(),
            df[["q_w", "q_x", "q_y", "q_z"]].to_numpy(),
        )
    return _INPUTS[hours]


CPU: dict[str, list[float]] = {}
"""Process CPU time of each timed call of a case, by case name (this process only)."""


def _cpu(name: str, fn: Callable[[], object]) -> Callable[[], object]:
    def timed() -> object:
        c0 = time.process_time()
        out = fn()
        CPU.setdefault(name, []).append(time.process_time() - c0)
        return out

    return timed


def case_run(hours: float, every_column: bool = False) -> tuple[Callable[[], object], float]:
    """``DeploymentController().run`` into a fresh Trace; ``every_column``: then read all 45."""
    from controller import DeploymentController

    inputs = _inputs(hours)

    def once() -> object:
        trace = DeploymentController().run(inputs)
        if every_column:
            for name in trace.columns:
                trace[name]
        return trace

    return _cpu(f"run{every_column}", once), float(len(inputs))


def case_reused(hours: float) -> tuple[Callable[[], object], float]:
    """``run`` into one reused buffer (whatever shape this revision's ``run`` takes)."""
    from controller import TRACE_COLUMNS, DeploymentController
    from controller import kernel as K

    inputs = _inputs(hours)
    n = len(inputs)
    n_run = getattr(K, "N_RUN", None)
    buf = np.zeros((n_run, n) if n_run else (n, len(TRACE_COLUMNS)))
    return _cpu("reused", lambda: DeploymentController().run(inputs, out=buf)), float(n)


def case_step(hours: float, samples: int) -> tuple[Callable[[], object], float]:
    """The Python ``step`` loop over the first ``samples`` samples."""
    from controller import DeploymentController

    inputs = _inputs(hours)
    m = min(samples, len(inputs))

    def loop() -> None:
        ctl = DeploymentController()
        for i in range(m):
            ctl.step(inputs.t[i], inputs.acc[i], inputs.gyro[i], inputs.q[i])

    return loop, float(m)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--step-samples", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--compile-repeat", type=int, default=1, help="cold compiles (each ~20 s)")
    B.add_argument(ap)
    args = ap.parse_args()
    with H.session("controller throughput (bench_controller.py)"):
        report(args)


TARGET = 8e6
"""Issue 16: samples/s of ``run`` with a fresh Trace, one core."""


def report(args: argparse.Namespace) -> None:
    """Every measurement, printed."""
    base = B.start(args, "bench_controller")
    roots = [("previous", base.tree)] if base else []
    for side, root in [*roots, ("now", ROOT)] if args.compile_repeat > 0 else []:
        cold, warm = compile_times(args.compile_repeat, root)
        print(f"compile, {side}: first call, cold numba cache {cold.spread()}; "
              f"next process, warm cache {warm.spread()}")  # fmt: skip
    h = args.hours
    cases: list[tuple[str, Any, dict[str, Any]]] = [
        ("run, fresh Trace", case_run, {"hours": h}),
        ("run, fresh Trace, every column read", case_run, {"hours": h, "every_column": True}),
        ("run, reused Trace buffer", case_reused, {"hours": h}),
        ("step loop (Python calls)", case_step, {"hours": h, "samples": args.step_samples}),
    ]
    print(f"\nseries: {h * 3.6:.2f} M samples ({h:g} h at 1 kHz, synthetic_session); median of "
          f"{args.repeat} after {args.warmup} warm-up, previous and now interleaved")  # fmt: skip
    rows: dict[str, list[H.Timing]] = {}
    for name, case, kw in cases:
        rows[name] = B.compare([(name, case, kw)], base, repeat=args.repeat,
                               warmup=args.warmup, unit="samples")[name]  # fmt: skip
        H.print_comparison(rows[name], baseline="previous", title=f"\n{name}")
    for key, label in (("runFalse", "run, fresh Trace"), ("reused", "run, reused Trace buffer")):
        cpu = CPU.get(key, [])[args.warmup :]
        if cpu:
            n = rows[label][-1].count or 0.0
            med = float(np.median(cpu))
            print(f"now, {label}: process CPU time {med:.3f} s per call, "
                  f"{n / med / 1e6:.2f} M samples/s of CPU")  # fmt: skip
    now = rows["run, fresh Trace"][-1]
    verdict = "met" if now.rate >= TARGET else "MISSED"
    print(f"\ntarget >= {TARGET / 1e6:g} M samples/s for run with a fresh Trace: {verdict} "
          f"({now.rate / 1e6:.2f} M samples/s median wall; best repeat "
          f"{(now.count or 0.0) / now.min / 1e6:.2f})")  # fmt: skip
    if base:
        prev = rows["run, fresh Trace"][0]
        print(f"run, fresh Trace: now / previous {now.rate / prev.rate:.2f}x (medians, same run)")


if __name__ == "__main__":
    main()
