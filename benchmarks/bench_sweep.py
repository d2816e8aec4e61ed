"""Sweep throughput: 10,000 throws of 5 s at 1 kHz with 1 and with 2 local workers.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_sweep.py [--throws 10000] [--chunk 250]
        [--repeat 3] [--warmup 1] [--baseline REV]

Each run is a full ``flightlog.sweep.runner.run_sweep`` on a Dask LocalCluster
(start-up, numba cache load in each worker, chunks, Parquet writes included),
with the default controller, uniform random attitudes, spins up to 8 rad/s per
axis.  A row of its own times the LocalCluster's start and close alone (the
fixed cost inside every sweep's wall time).

Previous and now: every row is measured on this tree and, in its own process, on
a baseline revision (:mod:`_baseline`; ``--baseline REV``, default the merge-base
with main), repeats interleaved, and printed one above the other with the ratio.

Rates count *executed* vehicle-steps: a throw that crashes stops early (the sweep
flies outcomes only), so the steps are counted from each throw's outcome
(``O_T_END`` / dt), in an untimed inline pass over the same chunks, on each side;
the tables of that pass are compared with the timed runs' on this tree.

Targets (issue 16): the 10,000 throws in at most 8 s on 2 workers, and 2 workers at
least 1.8 times as fast as 1.
"""

from __future__ import annotations

import argparse
import atexit
import functools
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import _baseline as B
import _harness as H  # first: it points numba's cache at a temporary folder
import numpy as np

ROOT = B.use_code_root()  # this tree, or the baseline's export inside its child process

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

_TMP = Path(tempfile.mkdtemp(prefix="flightlog-bench-sweep-"))
atexit.register(shutil.rmtree, _TMP, ignore_errors=True)  # the baseline child's too
TABLES: dict[int, Any] = {}
"""The last table of each worker count (this process)."""


@functools.cache
def _spec(throws: int, chunk: int) -> Any:
    from flightlog.sweep.chunk import run_chunk
    from flightlog.sweep.load import load_spec

    path = _TMP / f"bench-{throws}-{chunk}.toml"
    path.write_text(SWEEP.format(throws=throws, chunk=chunk))
    spec = load_spec(path)
    run_chunk(spec, 0)  # compile (or load the cache) in this process once
    return spec


@functools.cache
def executed_steps(throws: int, chunk: int) -> tuple[float, Any]:
    """Plant steps the sweep's throws actually execute, and the table, from an inline pass.

    ``sim.kernel.run_batch`` is wrapped (in this process only) to read every
    throw's outcome vector after it has flown.
    """
    import pandas as pd

    import sim.kernel as K
    from flightlog.sweep.chunk import run_chunk
    from plant import layout as X
    from sim.outcome import O_T_END

    spec = _spec(throws, chunk)
    real = K.run_batch
    steps = [0.0]

    def counting(P: Any, PP: Any, SC: Any, seeds: Any, OUT: Any, *rest: Any) -> None:
        real(P, PP, SC, seeds, OUT, *rest)
        steps[0] += float(np.round(OUT[:, O_T_END] / SC[:, X.SC_DT]).sum())

    K.run_batch = counting
    try:
        table = pd.concat([run_chunk(spec, k) for k in range(spec.n_chunks)], ignore_index=True)
    finally:
        K.run_batch = real
    return steps[0], table


def case_sweep(throws: int, chunk: int, workers: int) -> tuple[Callable[[], object], float]:
    """A full ``run_sweep`` on a fresh LocalCluster of ``workers``; executed steps per call."""
    from flightlog.sweep.chunk import run_chunk
    from flightlog.sweep.runner import run_sweep

    spec = _spec(throws, chunk)
    out = _TMP / f"w{workers}"

    def once() -> None:
        shutil.rmtree(out, ignore_errors=True)  # a few dozen files: noise beside the sweep
        TABLES[workers] = run_sweep(spec, out, run_chunk, workers=workers, show_progress=False)

    return once, executed_steps(throws, chunk)[0]


def case_cluster(workers: int) -> tuple[Callable[[], object], None]:
    """Start a LocalCluster of ``workers`` (as a sweep does), connect, close it."""
    from flightlog.sweep.backend import dask_client

    def once() -> None:
        with dask_client(None, workers):
            pass

    return once, None


def main() -> int:
    """Run every measurement and print a table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--throws", type=int, default=10_000)
    ap.add_argument("--chunk", type=int, default=250)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=1)
    B.add_argument(ap)
    args = ap.parse_args()
    with H.session("Monte Carlo sweep on a local Dask cluster (bench_sweep.py)"):
        report(args)
    return 0


def report(args: argparse.Namespace) -> None:
    """Time the sweeps, count the executed steps, print the tables."""
    base = B.start(args, "bench_sweep")
    spec = _spec(args.throws, args.chunk)
    nominal = args.throws * spec.duration * 1000.0
    variant = spec.contenders[0].label
    print(f"\n{args.throws:,} throws x {spec.duration:g} s at 1 kHz, chunks of {args.chunk}, "
          f"controller {variant!r}: {nominal / 1e6:.1f} M nominal vehicle-steps; "
          f"median of {args.repeat} after {args.warmup} warm-up, previous and now interleaved; "
          "rates count the vehicle-steps executed")  # fmt: skip
    medians: dict[int, float] = {}
    for workers in (1, 2):
        name = f"{workers} worker{'s' if workers > 1 else ''}"
        kw = {"throws": args.throws, "chunk": args.chunk, "workers": workers}
        rows = B.compare([(name, case_sweep, kw)], base, repeat=args.repeat,
                         warmup=args.warmup, unit="vehicle-steps")[name]  # fmt: skip
        medians[workers] = rows[-1].median
        target = "; target <= 8 s at 10,000 throws" if workers == 2 else ""
        H.print_comparison(rows, baseline="previous", title=f"\nsweep, {name}{target}")
        if base and rows[0].count != rows[1].count:
            print(f"  NOTE: executed steps differ: previous {rows[0].count}, now {rows[1].count}")
    for workers in (1, 2):
        name = f"LocalCluster start + close, {workers} worker{'s' if workers > 1 else ''}"
        rows = B.compare([(name, case_cluster, {"workers": workers})], base,
                         repeat=args.repeat, warmup=args.warmup)[name]  # fmt: skip
        H.print_comparison(rows, baseline="previous", title=f"\n{name}")

    executed, inline = executed_steps(args.throws, args.chunk)
    print(f"\nexecuted {executed / 1e6:.1f} M of {nominal / 1e6:.1f} M nominal vehicle-steps "
          f"({executed / nominal:.0%}; crashed throws stop early)")  # fmt: skip
    ratio = medians[1] / medians[2]
    print(f"now: scaling 2 workers / 1 worker: {ratio:.2f}x (target >= 1.8)")
    at_10k = medians[2] * 10_000 / args.throws
    how = "measured" if args.throws == 10_000 else f"extrapolated from {args.throws:,}"
    verdict = "met" if at_10k <= 8 else "MISSED"
    print(f"now: 10,000 throws on 2 workers in <= 8 s: {verdict} ({at_10k:.1f} s, median, {how})")
    same = TABLES[1].equals(TABLES[2])
    same_inline = TABLES[1].equals(inline)
    print(f"now: tables identical for 1 and 2 workers: {same}; and to the counting pass: "
          f"{same_inline}")  # fmt: skip
    rec = TABLES[2]["recovered"].mean()
    print(f"recovered: {100 * rec:.1f} % of throws ({variant})")


if __name__ == "__main__":
    sys.exit(main())
