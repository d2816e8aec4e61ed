"""Controller throughput: ``run`` over a synthetic hour at 1 kHz vs the ``step`` loop.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_controller.py [--hours 1.0] [--step-samples 100000]
        [--repeat 3] [--warmup 1] [--compile-repeat 1]

The series is :func:`flightlog.synthetic.synthetic_session`: throws back to back
(ground, push, tumbling free fall, recovery, hover) with sensor noise, so every
branch of the controller is exercised.  Target (issue 2): the hour (3.6 M
samples) in under 1 s on one core, i.e. >= 3.6 M samples/s.

Timing is :mod:`_harness`'s: one warm-up call, then the median of ``--repeat``
calls with min and max, the three entry points interleaved; compile times are
first calls in fresh processes, each cold one with its own empty numba cache.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from typing import Any

import _harness as H
import numpy as np

COMPILE = (
    "import time; t=time.perf_counter();"
    "from controller import DeploymentController;"
    "c=DeploymentController(); c.step(0.0,(0,0,9.81),(0,0,0),(1,0,0,0));"
    "import numpy as np; from controller import ControllerInputs;"
    "c.run(ControllerInputs.from_arrays([1.0],[[0,0,9.81]],[[0,0,0]],[[1,0,0,0]]));"
    "print(time.perf_counter()-t)"
)


def first_call(env: dict[str, str]) -> float:
    """Import plus the first ``step`` and ``run`` in a fresh process [s]."""
    return float(subprocess.check_output([sys.executable, "-c", COMPILE], env=env).decode())


def compile_times(repeat: int) -> tuple[H.Timing, H.Timing]:
    """(cold: an empty cache each time, warm: the next process finding that cache)."""
    cold, warm = [], []
    for _ in range(repeat):
        with H.scratch_cache() as env:
            cold.append(first_call(env))
            warm.append(first_call(env))
    return H.from_times("empty cache", cold), H.from_times("with cache", warm)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--step-samples", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--compile-repeat", type=int, default=1, help="cold compiles (each ~20 s)")
    args = ap.parse_args()

    from controller import TRACE_COLUMNS, ControllerInputs, DeploymentController
    from flightlog.synthetic import synthetic_session

    with H.session("controller throughput (bench_controller.py)"):
        cold, warm = compile_times(args.compile_repeat)
        made: list[Any] = []
        gen = H.measure(
            lambda: made.append(synthetic_session(args.hours * 3600.0, rate=1000.0)),
            repeat=1,
            warmup=0,
        )  # not a figure of the controller: a note on the input
        df = made.pop()
        inputs = ControllerInputs.from_arrays(
            df["t"].to_numpy(),
            df[["acc_x", "acc_y", "acc_z"]].to_numpy(),
            df[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(),
            df[["q_w", "q_x", "q_y", "q_z"]].to_numpy(),
        )
        del df
        n = len(inputs)
        m = min(args.step_samples, n)
        buf = np.empty((n, len(TRACE_COLUMNS)))

        def step_loop() -> None:
            ctl = DeploymentController()
            for i in range(m):
                ctl.step(inputs.t[i], inputs.acc[i], inputs.gyro[i], inputs.q[i])

        runs = H.compare(
            [
                H.Contender("run (whole series)", lambda: DeploymentController().run(inputs),
                            n, "samples"),
                H.Contender("run, reused Trace buffer",
                            lambda: DeploymentController().run(inputs, out=buf), n, "samples"),
                H.Contender("step loop (Python calls)", step_loop, m, "samples"),
            ],
            repeat=args.repeat,
            warmup=args.warmup,
        )  # fmt: skip
        run, _, step = runs

        print(f"\nseries: {n:,} samples ({n / 1000 / 3600:.2f} h at 1 kHz), "
              f"generated in {gen.median:.1f} s")  # fmt: skip
        print(f"first call, cold numba cache: {cold.spread()}")
        print(f"next process, warm cache:     {warm.spread()}")
        H.print_comparison(runs, title="\nentry points (median of repeats, interleaved)")
        print(f"run / step speed ratio: {run.rate / step.rate:.0f}x")
        rate = run.rate
        verdict = "met" if rate >= 3.6e6 else "MISSED"
        print(f"target >= 3.6 M samples/s for run: {verdict} ({rate / 1e6:.2f} M samples/s, "
              f"median; best repeat {n / run.min / 1e6:.2f})")  # fmt: skip
        print(
            "(run allocates a fresh 1.3 GB Trace per hour; its first touch is operating-system "
            "time, which the reused-buffer line leaves out)"
        )


if __name__ == "__main__":
    main()
