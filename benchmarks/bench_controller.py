"""Controller throughput: ``run`` over a synthetic hour at 1 kHz vs the ``step`` loop.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_controller.py [--hours 1.0] [--step-samples 100000]

The series is :func:`flightlog.synthetic.synthetic_session`: throws back to back
(ground, push, tumbling free fall, recovery, hover) with sensor noise, so every
branch of the controller is exercised.  Target (issue 2): the hour (3.6 M
samples) in under 1 s on one core, i.e. >= 3.6 M samples/s.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

import numpy as np


def compile_times() -> tuple[float, float]:
    """First-call time in a fresh process with the on-disk cache cleared, then with it warm."""
    code = (
        "import time; t=time.perf_counter();"
        "from controller import DeploymentController;"
        "c=DeploymentController(); c.step(0.0,(0,0,9.81),(0,0,0),(1,0,0,0));"
        "import numpy as np; from controller import ControllerInputs;"
        "c.run(ControllerInputs.from_arrays([1.0],[[0,0,9.81]],[[0,0,0]],[[1,0,0,0]]));"
        "print(time.perf_counter()-t)"
    )
    env = dict(os.environ)
    cold_env = dict(
        env, NUMBA_CACHE_DIR=os.path.join("/tmp", f"flightlog-bench-cache-{os.getpid()}")
    )
    cold = float(subprocess.check_output([sys.executable, "-c", code], env=cold_env).decode())
    warm = float(subprocess.check_output([sys.executable, "-c", code], env=cold_env).decode())
    return cold, warm


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--step-samples", type=int, default=100_000)
    args = ap.parse_args()

    from controller import ControllerInputs, DeploymentController
    from flightlog.synthetic import synthetic_session

    cold, warm = compile_times()
    t0 = time.perf_counter()
    df = synthetic_session(args.hours * 3600.0, rate=1000.0)
    t_gen = time.perf_counter() - t0
    inputs = ControllerInputs.from_arrays(
        df["t"].to_numpy(),
        df[["acc_x", "acc_y", "acc_z"]].to_numpy(),
        df[["gyro_x", "gyro_y", "gyro_z"]].to_numpy(),
        df[["q_w", "q_x", "q_y", "q_z"]].to_numpy(),
    )
    n = len(inputs)
    DeploymentController().run(
        ControllerInputs.from_arrays(
            inputs.t[:10], inputs.acc[:10], inputs.gyro[:10], inputs.q[:10]
        )
    )  # warm-up

    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        trace = DeploymentController().run(inputs)
        runs.append(time.perf_counter() - t0)
        del trace
    t_run = min(runs)

    buf = np.empty((n, len(trace_columns())))
    reused = []
    for _ in range(3):
        t0 = time.perf_counter()
        DeploymentController().run(inputs, out=buf)
        reused.append(time.perf_counter() - t0)
    t_reused = min(reused)

    m = min(args.step_samples, n)
    ctl = DeploymentController()
    t0 = time.perf_counter()
    for i in range(m):
        ctl.step(inputs.t[i], inputs.acc[i], inputs.gyro[i], inputs.q[i])
    t_step = time.perf_counter() - t0

    print(f"series: {n:,} samples ({n / 1000 / 3600:.2f} h at 1 kHz), generated in {t_gen:.1f} s")
    print(f"first call, cold numba cache: {cold:.2f} s; next process, warm cache: {warm:.2f} s")
    print(f"{'entry point':<28}{'samples':>12}{'time [s]':>11}{'samples/s':>14}")
    print(f"{'run (whole series)':<28}{n:>12,}{t_run:>11.3f}{n / t_run:>14,.0f}")
    print(f"{'run, reused Trace buffer':<28}{n:>12,}{t_reused:>11.3f}{n / t_reused:>14,.0f}")
    print(f"{'step loop (Python calls)':<28}{m:>12,}{t_step:>11.3f}{m / t_step:>14,.0f}")
    print(f"run / step speed ratio: {(n / t_run) / (m / t_step):.0f}x")
    print(f"run times of 3 repeats [s]: {', '.join(f'{r:.3f}' for r in runs)}")
    verdict = "met" if n / t_run >= 3.6e6 else "MISSED"
    print(f"target >= 3.6 M samples/s for run: {verdict} ({n / t_run / 1e6:.2f} M samples/s)")
    print(
        "(run allocates a fresh 1.3 GB Trace per hour; its first touch is operating-system "
        "time, which the reused-buffer line leaves out)"
    )


def trace_columns() -> tuple[str, ...]:
    """The Trace's column names."""
    from controller import TRACE_COLUMNS

    return TRACE_COLUMNS


if __name__ == "__main__":
    main()
