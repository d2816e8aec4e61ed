"""Import speed and memory: flightlog's MCAP / ROS 2 bag importers against bare library loops.

Speed: a 200k-message IMU log is written as MCAP and as ROS 2 bags (sqlite3 and
mcap storage) with flightlog's writers in a temporary directory, then read by

* ``flightlog`` -- ``open_log`` (what users get: import, conversion, gravity
  self-test) and the importer alone;
* ``flightlog, generic decode`` -- the same importer with the batched fixed-block
  decoder switched off (every message through the library deserializer), the
  reason :mod:`flightlog.importers._fixedblock` exists;
* ``bare rosbags`` -- ``AnyReader.messages()`` + ``deserialize`` and nothing else
  (the baseline the issue quotes, about 100k msgs/s);
* ``bare mcap`` -- mcap's reader + mcap-ros2-support decoder (``iter_decoded_messages``).

Memory: a ~1 GB and a ~0.25 GB IMU log (MCAP, uncompressed chunks, and a
ROS 2 sqlite3 bag) are generated once into ``--big-dir`` and each imported in a
fresh subprocess; peak RSS (``VmHWM``) is reported beside the RSS before the
import and the size of the resulting DataFrames, so "flat" can be judged: the
import streams (one chunk or one query batch in flight), so memory grows with
the *output* -- about 104 B per IMU message of preallocated arrays while
reading, plus the 48-56 B per message frames built from them -- not with the
file.

Run: ``.venv/bin/python benchmarks/bench_import.py`` (``--skip-big`` for speed only).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flightlog.importers import ImportOptions, get_importer, open_log
from flightlog.types import FlightLog, LogMetadata, make_stream
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros2BagWriter

START_NS = 1_700_000_000_000_000_000
OPTS = ImportOptions(progress=False)
BYTES_PER_MESSAGE = 371  # uncompressed MCAP: message record 355 B + its index entry 16 B


def imu_log(n: int, seed: int = 0) -> FlightLog:
    """``n`` IMU samples at 1 kHz: level, at rest, with noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 1e-3
    acc = rng.normal(0.0, 0.05, (n, 3)) + np.array([0.0, 0.0, 9.81])
    gyro = rng.normal(0.0, 0.01, (n, 3))
    imu = make_stream(
        t,
        acc_x=acc[:, 0],
        acc_y=acc[:, 1],
        acc_z=acc[:, 2],
        gyro_x=gyro[:, 0],
        gyro_y=gyro[:, 1],
        gyro_z=gyro[:, 2],
    )
    return FlightLog({"imu": imu}, LogMetadata(start_ns=START_NS))


def best(fn: Callable[[], int], repeat: int) -> tuple[float, int]:
    """Median wall time [s] over ``repeat`` runs and the count the function returned."""
    times, count = [], 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        count = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), count


def bare_rosbags(bag: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    n = 0
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        for conn, _, raw in r.messages():
            r.deserialize(raw, conn.msgtype)
            n += 1
    return n


def bare_mcap(path: Path) -> int:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    n = 0
    with path.open("rb") as fh:
        for _ in make_reader(fh, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            n += 1
    return n


def ours(path: Path, full: bool = True) -> int:
    if full:
        return len(open_log(path, OPTS)["imu"])
    name = "mcap" if path.suffix == ".mcap" else "ros2bag"
    return len(get_importer(name).read(path, OPTS)["imu"])


def generic_decode(path: Path) -> int:
    """Our importer with the batched fixed-block decoder off (ablation; patched here only)."""
    import flightlog.importers.mcap as mcap_mod
    import flightlog.importers.rosbag as bag_mod

    orig = mcap_mod.raw_handler

    def slow(sink: object, decode: object, fast: object) -> object:
        return orig(sink, decode, None)  # type: ignore[arg-type]

    mcap_mod.raw_handler, bag_mod.raw_handler = slow, slow  # type: ignore[assignment]
    try:
        return ours(path, full=False)
    finally:
        mcap_mod.raw_handler, bag_mod.raw_handler = orig, orig


def speed(n: int, repeat: int) -> list[tuple[str, str, float, int]]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_import.") as tmp:
        d = Path(tmp)
        log = imu_log(n)
        files = {
            "MCAP (zstd)": McapWriter().write(log, d / "imu.mcap"),
            "ROS 2 sqlite3": Ros2BagWriter("sqlite3").write(log, d / "imu_sqlite3"),
            "ROS 2 mcap storage": Ros2BagWriter("mcap").write(log, d / "imu_ros2mcap"),
        }
        ours(files["MCAP (zstd)"])  # warm-up: imports, typestores, numba in the self-test
        for label, path in files.items():
            cases = [
                ("flightlog open_log", lambda p=path: ours(p)),
                ("flightlog importer only", lambda p=path: ours(p, full=False)),
                ("flightlog, generic decode", lambda p=path: generic_decode(p)),
            ]
            if label == "MCAP (zstd)":
                cases.append(("bare mcap + mcap_ros2", lambda p=path: bare_mcap(p)))
            else:
                cases.append(("bare rosbags AnyReader", lambda p=path: bare_rosbags(p)))
            for what, fn in cases:
                sec, count = best(fn, repeat)
                assert count == n, (label, what, count)
                rows.append((label, what, sec, count))
    return rows


# ---- memory, in subprocesses -------------------------------------------------------------


def status_mb(field: str) -> float:
    """``VmRSS`` (now) or ``VmHWM`` (peak) of this process [MB].

    ``ru_maxrss`` is not used: on Linux it survives fork + exec, so a child
    would report its parent's peak.
    """
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def measure(path: Path) -> dict[str, float]:
    """Import ``path`` once in this (fresh) process; RSS figures in MB.

    A tiny log of the same format is imported first so that loading the
    libraries does not count as the import's memory.
    """
    name = "mcap" if path.suffix == ".mcap" else "ros2bag"
    with tempfile.TemporaryDirectory(prefix="bench_import.") as tmp:
        small = imu_log(1000)
        warm = (
            McapWriter().write(small, Path(tmp) / "w.mcap")
            if name == "mcap"
            else (Ros2BagWriter().write(small, Path(tmp) / "w"))
        )
        get_importer(name).read(warm, OPTS)
    before_peak = status_mb("VmHWM")
    before = status_mb("VmRSS")
    t0 = time.perf_counter()
    log = get_importer(name).read(path, OPTS)
    sec = time.perf_counter() - t0
    peak = status_mb("VmHWM")
    frame = (
        sum(df.memory_usage(index=True, deep=False).sum() for df in log.streams.values()) / 2**20
    )
    return {
        "rows": len(log["imu"]),
        "seconds": sec,
        "rss_before": before,
        "peak_before": before_peak,
        "peak": peak,
        "frames_mb": frame,
    }


def big_files(d: Path, gb: float) -> dict[str, Path]:
    """Generate (once) the big logs; returns label -> path."""
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    for scale in (gb / 4, gb):
        n = int(scale * 2**30 / BYTES_PER_MESSAGE)
        for kind in ("mcap", "sqlite3"):
            path = d / (f"imu_{n}.mcap" if kind == "mcap" else f"imu_{n}_sqlite3")
            if not (path.exists() and (d / f"{path.name}.done").exists()):
                print(f"generating {path} ({n} messages) ...", file=sys.stderr, flush=True)
                log = imu_log(n, seed=1)
                if kind == "mcap":
                    McapWriter(compression="none").write(log, path)
                else:
                    Ros2BagWriter("sqlite3", force=True).write(log, path)
                (d / f"{path.name}.done").write_text(str(n))
            out[f"{'MCAP' if kind == 'mcap' else 'ROS 2 sqlite3'} {_size(path)}"] = path
    return out


def _size(path: Path) -> str:
    size = sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size
    return f"{size / 2**30:.2f} GiB"


def memory(d: Path, gb: float) -> list[tuple[str, dict[str, float]]]:
    rows = []
    for label, path in big_files(d, gb).items():
        res = subprocess.run(
            [sys.executable, __file__, "--measure", str(path)],
            check=True,
            capture_output=True,
            text=True,
        )
        rows.append((label, json.loads(res.stdout)))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--messages", type=int, default=200_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--big-gb", type=float, default=1.0)
    ap.add_argument("--big-dir", type=Path, default=Path("/tmp/flightlog_bench"))
    ap.add_argument("--skip-big", action="store_true")
    ap.add_argument("--measure", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure is not None:
        print(json.dumps(measure(args.measure)))
        return
    print(f"IMU import speed, {args.messages} messages, median of {args.repeat} runs")
    print(f"{'file':<20} {'reader':<28} {'s':>7} {'msgs/s':>10}")
    for label, what, sec, count in speed(args.messages, args.repeat):
        print(f"{label:<20} {what:<28} {sec:7.3f} {count / sec:10,.0f}")
    if args.skip_big:
        return
    print("\nPeak memory, importer alone, one fresh process per file (MB)")
    print(
        f"{'file':<24} {'messages':>9} {'s':>6} {'RSS before':>10} {'peak':>8} "
        f"{'peak - before':>13} {'result frames':>13}"
    )
    for label, r in memory(args.big_dir, args.big_gb):
        print(
            f"{label:<24} {r['rows']:>9,} {r['seconds']:6.1f} {r['rss_before']:10.0f} "
            f"{r['peak']:8.0f} {r['peak'] - r['rss_before']:13.0f} {r['frames_mb']:13.0f}"
        )


if __name__ == "__main__":
    main()
