"""Peak memory and time of ``flightlog replay LONG.csv --out t.parquet`` on a long IMU log.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_memory.py [--hours 2.78] [--log /tmp/long.csv]
        [--repeat 1] [--baseline REV]

The log: an IMU-only canonical CSV (``t, acc_*, gyro_*``; no attitude stream, so the
replay estimates it), 10 M rows at 1 kHz by default (2.8 h), made of
:func:`flightlog.log.synthetic.synthetic_session` chunks of 1000 s (throws back to back
with sensor noise), ``t`` on the exact millisecond grid, the IMU rounded to 6
decimals; about 0.65 GB.  Written once into ``--log`` (kept there when given, else
in a temporary folder), not timed.

Each row is the command in a fresh process, ``python -m cli.main replay LOG --out
FILE.parquet``, on this tree and on the baseline revision (:mod:`_baseline`,
default the merge-base with main), interleaved: wall time and the peak resident set
of the process (``ru_maxrss`` of the waited-for child, as ``/usr/bin/time -v``
prints it as "Maximum resident set size").  Both sides' Parquet files are read
back and compared (``pyarrow.Table.equals``, schema metadata included).

Target (issue 27): peak RSS <= 2 GB, time not worse (was 9.77 GB, 37.7 s).
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _baseline as B
import _harness as H  # first: it points numba's cache at a temporary folder

ROOT = B.use_code_root()

TARGET_RSS_GB = 2.0
CHUNK_S = 1000.0
IMU = ("t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")


def make_long_csv(path: Path, hours: float, rate: float = 1000.0) -> None:
    """Write the long IMU-only CSV (see the module docstring), a chunk at a time."""
    import numpy as np
    import pyarrow as pa
    import pyarrow.csv as pacsv

    from flightlog.log.synthetic import synthetic_session

    rows, per_chunk = round(hours * 3600.0 * rate), round(CHUNK_S * rate)
    tmp = path.with_name(path.name + ".part")
    with tmp.open("wb") as fh:
        fh.write((",".join(IMU) + "\n").encode())
        for k, first in enumerate(range(0, rows, per_chunk)):
            n = min(per_chunk, rows - first)
            df = synthetic_session(n / rate + 1.0, rate, seed=k).iloc[:n]
            cols = {"t": (first + np.arange(n)) / rate}  # the exact grid, shortest repr
            cols.update({c: np.round(df[c].to_numpy(), 6) for c in IMU[1:]})
            opts = pacsv.WriteOptions(include_header=False, quoting_style="none")
            pacsv.write_csv(pa.table(cols), fh, opts)
    tmp.replace(path)


def run_command(tree: Path, log: Path, out: Path) -> tuple[float, float]:
    """``python -m cli.main replay LOG --out OUT`` on ``tree``: (wall [s], peak RSS [GB])."""
    out.unlink(missing_ok=True)
    env = {**os.environ, "PYTHONPATH": str(tree)}
    cmd = [sys.executable, "-m", "cli.main", "replay", str(log), "--out", str(out)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}")
    return wall, usage.ru_maxrss * 1024 / 1e9  # Linux: kilobytes


def same_parquet(a: Path, b: Path) -> str:
    """Whether two Trace files hold the same table (schema and its metadata too)."""
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    if not ta.schema.equals(tb.schema, check_metadata=True):
        return "schemas differ"
    return "equal (pyarrow Table.equals, schema metadata included)" if ta.equals(tb) else "DIFFER"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1e7 / 3.6e6, help="log length [h]")
    ap.add_argument("--log", type=Path, help="the CSV (made when missing, kept)")
    ap.add_argument("--repeat", type=int, default=1)
    B.add_argument(ap)
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="flightlog-bench-memory-"))
    try:
        with H.session("peak memory of replay LONG.csv --out t.parquet (bench_memory.py)"):
            report(work, args)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def report(work: Path, args: argparse.Namespace) -> None:
    """Make the log, run the command on both trees, print time and peak RSS."""
    log = args.log or work / "long.csv"
    if not log.is_file():
        t0 = time.perf_counter()
        make_long_csv(log, args.hours)
        print(f"made {log} in {time.perf_counter() - t0:.0f} s (not timed below)")
    print(f"input: {log} ({log.stat().st_size / 1e6:.0f} MB)")
    rev = args.baseline or B.default_revision()
    trees = {"now": ROOT}
    if rev.lower() != "none":
        trees = {"previous": B.export(rev), **trees}
        print(f"previous: revision {rev[:12]}, exported")
    # the first run of each tree compiles the kernels into the shared cache: untimed
    figures: dict[str, list[tuple[float, float]]] = {side: [] for side in trees}
    for i in range(1 + args.repeat):
        for side, tree in list(trees.items())[:: 1 if i % 2 else -1]:
            result = run_command(tree, log, work / f"{side}.parquet")
            if i:
                figures[side].append(result)
    print(f"\n'python -m cli.main replay LOG --out FILE.parquet', median of {args.repeat} "
          "after 1 warm-up (compile)")  # fmt: skip
    for side, rows in figures.items():
        wall = statistics.median(w for w, _ in rows)
        rss = max(r for _, r in rows)
        print(f"  {side:>8}: {wall:7.1f} s wall, peak RSS {rss:6.2f} GB")
    if "previous" in trees:
        print("  Parquet: " + same_parquet(work / "previous.parquet", work / "now.parquet"))
    rss_now = max(r for _, r in figures["now"])
    verdict = "met" if rss_now <= TARGET_RSS_GB else "NOT met"
    print(f"\ntarget: peak RSS <= {TARGET_RSS_GB:g} GB: {verdict} ({rss_now:.2f} GB)")
    print(f"children's CPU: {resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime:.0f} s user")


if __name__ == "__main__":
    main()
