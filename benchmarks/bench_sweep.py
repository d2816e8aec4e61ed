"""Sweep throughput: 10,000 throws of 5 s at 1 kHz with 1 and with 2 local workers.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--throws 10000] [--chunk 250]
        [--repeat 3] [--warmup 1]

Each run is a full ``flightlog.sweep.runner.run_sweep`` on a Dask LocalCluster
(start-up, numba cache load in each worker, chunks, Parquet writes included),
with the default controller, uniform random attitudes, spins up to 8 rad/s per
axis.  The two contenders (1 and 2 workers) get the same warm-up and repeats,
interleaved (:mod:`_harness`); the median is reported with min and max.

Throws per second are beside *executed* vehicle-steps per second: a throw that
crashes stops early (the sweep flies outcomes only), so the steps are counted
from each throw's outcome (``O_T_END`` x the physics rate, to within one
controller period), in an untimed inline pass over the same chunks whose table
is checked equal to the timed runs'.  The nominal count (throws x duration x
1 kHz) is printed too: it credits crashed throws with steps never flown.

Target (issue 6): the 10,000 throws (50 M nominal vehicle-steps) in under 20 s,
and 2 workers at least 1.7 times as fast as 1.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
from pathlib import Path
from typing import Any

import _harness as H
import numpy as np

SWEEP = """
seed = 1
throws = {throws}
chunk = {chunk}
duration = 5.0
[attitude]
mode = "uniform"
[spin]
x = [-8, 8]
y = [-8, 8]
z = [-8, 8]
[release]
height = [1.0, 3.0]
[sensors]
gyro_noise = [0.0, 0.01]
acc_noise = [0.0, 0.2]
[airframe]
mass = 0.05
inertia = 0.1
k_f = 0.05
"""


def executed_steps(spec: Any) -> tuple[float, Any]:
    """Plant steps the sweep's throws actually execute, and the table, from an inline pass.

    ``sim.kernel.run_batch`` is wrapped (in this process only) to read every
    throw's outcome vector after it has flown.
    """
    import pandas as pd

    import sim.kernel as K
    from flightlog.sweep.chunk import run_chunk
    from plant import layout as X
    from sim.outcome import O_T_END

    real = K.run_batch
    steps = [0.0]

    def counting(P: Any, PP: Any, SC: Any, seeds: Any, OUT: Any) -> None:
        real(P, PP, SC, seeds, OUT)
        steps[0] += float(np.round(OUT[:, O_T_END] / SC[:, X.SC_DT]).sum())

    K.run_batch = counting
    try:
        table = pd.concat([run_chunk(spec, k) for k in range(spec.n_chunks)], ignore_index=True)
    finally:
        K.run_batch = real
    return steps[0], table


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--throws", type=int, default=10_000)
    ap.add_argument("--chunk", type=int, default=250)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    args = ap.parse_args()
    with H.session("Monte Carlo sweep on a local Dask cluster (bench_sweep.py)"):
        report(args)


def report(args: argparse.Namespace) -> None:
    """Time the sweeps, count the executed steps, print the table."""
    from flightlog.sweep.chunk import run_chunk
    from flightlog.sweep.runner import run_sweep
    from flightlog.sweep.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(SWEEP.format(throws=args.throws, chunk=args.chunk))
        spec = load_spec(path)
        run_chunk(spec, 0)  # compile (or load the cache) in this process once
        tables: dict[int, Any] = {}

        def contender(workers: int) -> H.Contender:
            out = Path(tmp) / f"w{workers}"

            def once() -> None:
                tables[workers] = run_sweep(
                    spec, out, run_chunk, workers=workers, show_progress=False
                )

            return H.Contender(
                f"{workers} worker{'s' if workers > 1 else ''}",
                once,
                args.throws,
                "throws",
                setup=lambda: shutil.rmtree(out, ignore_errors=True),
            )

        timings = H.compare([contender(1), contender(2)], repeat=args.repeat, warmup=args.warmup)
        executed, inline = executed_steps(spec)
        same = tables[1].equals(tables[2])
        same_inline = tables[1].equals(inline)

    nominal = args.throws * spec.duration * 1000.0
    variant = spec.contenders[0].label
    print(
        f"\n{args.throws:,} throws x {spec.duration:g} s at 1 kHz, chunks of {args.chunk}, "
        f"controller {variant!r}: {nominal / 1e6:.1f} M nominal vehicle-steps, "
        f"{executed / 1e6:.1f} M executed ({executed / nominal:.0%}; crashed throws stop early)"
    )
    H.print_comparison(timings, title=f"median of {args.repeat} after {args.warmup} warm-up")
    print(f"\n{'workers':<10}{'throws/s':>10}{'executed vehicle-steps/s':>27}{'nominal':>14}")
    for t in timings:
        print(
            f"{t.name:<10}{t.rate:>10,.0f}{executed / t.median:>27,.0f}{nominal / t.median:>14,.0f}"
        )
    one, two = timings
    ratio = one.median / two.median
    print(f"scaling 2 workers / 1 worker: {ratio:.2f}x (target >= 1.7)")
    best = min(one.median, two.median)
    at_10k = best * 10_000 / args.throws
    how = "measured" if args.throws == 10_000 else f"extrapolated from {args.throws:,}"
    verdict = "met" if at_10k < 20 else "MISSED"
    print(f"10,000 throws under 20 s: {verdict} ({at_10k:.1f} s, median, {how})")
    print(f"tables identical for 1 and 2 workers: {same}; and to the counting pass: {same_inline}")
    rec = tables[2]["recovered"].mean()
    print(f"recovered: {100 * rec:.1f} % of throws ({variant})")


if __name__ == "__main__":
    main()
