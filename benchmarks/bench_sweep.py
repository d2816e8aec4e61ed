"""Sweep throughput: 10,000 throws of 5 s at 1 kHz with 1 and with 2 local workers.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--throws 10000] [--chunk 250]

Each run is a full ``flightlog.sweep.runner.run_sweep`` on a Dask LocalCluster
(start-up, numba cache load in each worker, chunks, Parquet writes included),
with the paper variant, uniform random attitudes, spins up to 8 rad/s per axis.
Target (issue 6): the 10,000 throws (50 M vehicle-steps) in under 20 s, and
2 workers at least 1.7 times as fast as 1.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--throws", type=int, default=10_000)
    ap.add_argument("--chunk", type=int, default=250)
    args = ap.parse_args()

    import pandas as pd

    from flightlog.sweep.chunk import run_chunk
    from flightlog.sweep.runner import run_sweep
    from flightlog.sweep.spec import load_spec

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "bench.toml"
        path.write_text(SWEEP.format(throws=args.throws, chunk=args.chunk))
        spec = load_spec(path)
        steps = args.throws * spec.duration * 1000.0
        run_chunk(spec, 0)  # compile (or load the cache) in this process once
        rows = []
        tables = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            tables[workers] = run_sweep(spec, Path(tmp) / f"w{workers}", run_chunk, workers=workers)
            wall = time.perf_counter() - t0
            rows.append((workers, wall))
        same = tables[1].equals(tables[2])
    print(
        f"{args.throws:,} throws x {spec.duration:g} s at 1 kHz = "
        f"{steps / 1e6:.0f} M vehicle-steps, chunks of {args.chunk}"
    )
    print(f"{'workers':>8}{'wall [s]':>10}{'throws/s':>11}{'vehicle-steps/s':>17}")
    for workers, wall in rows:
        print(f"{workers:>8}{wall:>10.2f}{args.throws / wall:>11.0f}{steps / wall:>17,.0f}")
    ratio = rows[0][1] / rows[1][1]
    print(f"scaling 2 workers / 1 worker: {ratio:.2f}x (target >= 1.7)")
    best = min(w for _, w in rows)
    at_10k = best * 10_000 / args.throws
    how = "measured" if args.throws == 10_000 else f"extrapolated from {args.throws:,}"
    verdict = "met" if at_10k < 20 else "MISSED"
    print(f"10,000 throws under 20 s: {verdict} ({at_10k:.1f} s, {how})")
    print(f"tables identical for 1 and 2 workers: {same}")
    rec = tables[2]["recovered"].mean()
    print(f"recovered: {100 * rec:.1f} % of throws (paper variant)")
    _ = pd


if __name__ == "__main__":
    main()
