"""Import speed and memory: flightlog's MCAP / ROS 2 bag importers against bare library loops.

Speed: a 200k-message IMU log is written as MCAP and as ROS 2 bags (sqlite3 and
mcap storage) with flightlog's writers in a temporary directory, then read by

* ``flightlog`` -- ``open_log`` (what users get: import, conversion, gravity
  self-test) and the importer alone;
* ``flightlog, generic decode`` -- the same importer with the batched fixed-block
  decoder switched off (every message through the library deserializer), the
  reason :mod:`flightlog.importers.ros.fixedblock` exists;
* ``bare rosbags`` -- ``AnyReader.messages()`` + ``deserialize`` and nothing else
  (the baseline the issue quotes, about 100k msgs/s);
* ``bare mcap`` -- mcap's reader + mcap-ros2-support decoder (``iter_decoded_messages``);
* ``same output, ...`` -- the stock libraries doing what the importer does: mcap's
  reader (or rosbags' ``AnyReader`` for the bags) + rosbags' CDR deserializer, the
  same 10 fields per message (acceleration, rate, orientation) and the log time
  into preallocated numpy arrays; checked once against the importer's arrays.

Issue 24's criterion, ROS 2 mcap storage against plain MCAP (``open_log`` and the importer
alone, >= 0.9x wanted), is one comparison of the two files, repeats interleaved.  The bag's
storage file is uncompressed (``ros2 bag record``'s default), the plain MCAP zstd-chunked
(flightlog's writer's default), so the storage file is read without inflating chunks; an
uncompressed plain MCAP of the same messages is in that comparison too, like for like.

Every reader of one file gets the same warm-up and repeats (:mod:`_harness`,
median with min and max, repeats interleaved).

Memory: a ~1 GB and a ~0.25 GB IMU log (MCAP, uncompressed chunks, and a
ROS 2 sqlite3 bag) are generated once into ``--big-dir`` and each imported in a
fresh subprocess; peak RSS (``VmHWM``) is reported beside the RSS before the
import and the size of the resulting DataFrames, so "flat" can be judged: the
import streams (one chunk or one query batch in flight), so memory grows with
the *output* -- about 104 B per IMU message of preallocated arrays while
reading, plus the 48-56 B per message frames built from them -- not with the
file.

Previous vs now (issue 16): the ``flightlog`` rows are also measured on a baseline
revision in its own process (:mod:`_baseline`; ``--baseline REV``, default the
merge-base with main; ``none`` to skip), on the same files, repeats interleaved, and
printed side by side before the tables against the stock libraries (``--no-peers``
leaves those out: they take minutes).

Run: ``.venv/bin/python benchmarks/bench_import.py`` (``--skip-big`` for speed only).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _baseline as B
import _harness as H

B.use_code_root()  # this tree, or the baseline's export inside its child process

import numpy as np  # noqa: E402

from flightlog.importers import ImportOptions, get_importer, open_log  # noqa: E402
from flightlog.log.types import FlightLog, LogMetadata, make_stream  # noqa: E402
from flightlog.writers.mcap import McapWriter  # noqa: E402
from flightlog.writers.rosbag import Ros2BagWriter  # noqa: E402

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


IMU_TYPE = "sensor_msgs/msg/Imu"
FIELDS = 10  # acc x/y/z, gyro x/y/z, orientation w/x/y/z: what the importer keeps of an Imu


def _fill(out: np.ndarray, i: int, m: object) -> None:
    a, w, o = m.linear_acceleration, m.angular_velocity, m.orientation  # type: ignore[attr-defined]
    out[i] = (a.x, a.y, a.z, w.x, w.y, w.z, o.w, o.x, o.y, o.z)


def same_output_mcap(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """mcap's reader + rosbags' CDR deserializer: log time [ns] and the 10 fields per message."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        n = summary.statistics.message_count
        t, out, i = np.empty(n, dtype=np.int64), np.empty((n, FIELDS)), 0
        for _, _, message in reader.iter_messages(topics=["/imu"]):
            _fill(out, i, store.deserialize_cdr(message.data, IMU_TYPE))
            t[i] = message.log_time
            i += 1
    return t[:i], out[:i]


def same_output_rosbags(bag: Path) -> tuple[np.ndarray, np.ndarray]:
    """rosbags' reader + deserializer: log time [ns] and the 10 fields per message."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        cons = [c for c in r.connections if c.topic == "/imu"]
        n = sum(c.msgcount for c in cons)
        t, out, i = np.empty(n, dtype=np.int64), np.empty((n, FIELDS)), 0
        for conn, stamp, raw in r.messages(connections=cons):
            _fill(out, i, r.deserialize(raw, conn.msgtype))
            t[i] = stamp
            i += 1
    return t[:i], out[:i]


def check_same_output(path: Path, reader: object) -> None:
    """The stock-library row yields what the importer yields (acc, gyro, relative time)."""
    t_ns, fields = reader(path)  # type: ignore[operator]
    imu = get_importer("mcap" if path.suffix == ".mcap" else "ros2bag").read(path, OPTS)["imu"]
    cols = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
    np.testing.assert_array_equal(fields[:, :6], imu[cols].to_numpy())
    np.testing.assert_allclose((t_ns - t_ns[0]) * 1e-9, imu["t"].to_numpy(), rtol=0, atol=1e-9)


def ours(path: Path, full: bool = True) -> int:
    if full:
        return len(open_log(path, OPTS)["imu"])
    name = "mcap" if path.suffix == ".mcap" else "ros2bag"
    return len(get_importer(name).read(path, OPTS)["imu"])


def generic_decode(path: Path) -> int:
    """Our importer with the batched fixed-block decoder off (ablation; patched here only)."""
    import flightlog.importers.mcap.importer as mcap_mod
    import flightlog.importers.ros.bags as bag_mod

    orig = mcap_mod.raw_handler

    def slow(sink: object, decode: object, fast: object) -> object:
        return orig(sink, decode, None)  # type: ignore[arg-type]

    mcap_mod.raw_handler, bag_mod.raw_handler = slow, slow  # type: ignore[assignment]
    try:
        return ours(path, full=False)
    finally:
        mcap_mod.raw_handler, bag_mod.raw_handler = orig, orig


def write_files(d: Path, n: int) -> dict[str, Path]:
    """The three speed files of ``n`` IMU messages in ``d``: label -> path."""
    log = imu_log(n)
    return {
        "MCAP (zstd)": McapWriter().write(log, d / "imu.mcap"),
        "ROS 2 sqlite3": Ros2BagWriter("sqlite3").write(log, d / "imu_sqlite3"),
        "ROS 2 mcap storage": Ros2BagWriter("mcap").write(log, d / "imu_ros2mcap"),
    }


def case_import(path: str, full: bool, n: int) -> tuple[object, float]:
    """A :mod:`_baseline` case: ``open_log`` (``full``) or the importer alone on ``path``."""
    p = Path(path)
    return (lambda: ours(p, full)), float(n)


def previous_vs_now(
    files: dict[str, Path], n: int, base: B.Baseline | None, repeat: int, warmup: int
) -> None:
    """The ``flightlog`` rows on the baseline revision and on this tree, side by side."""
    for label, path in files.items():
        for what, full in (("open_log", True), ("importer only", False)):
            name = f"{label}, {what}"
            kw = {"path": str(path), "full": full, "n": n}
            rows = B.compare([(name, case_import, kw)], base, repeat=repeat, warmup=warmup,
                             unit="msgs")  # fmt: skip
            H.print_comparison(rows[name], baseline="previous", title=f"\n{name}")


def storage_vs_plain(files: dict[str, Path], n: int, repeat: int, warmup: int) -> None:
    """Issue 24's criterion: a ROS 2 bag in mcap storage imports at the speed of a plain
    MCAP file of the same messages (>= 0.9x), both read in one comparison, repeats
    interleaved, so the machine's load falls on both alike."""
    plain = dict(files)
    d = files["MCAP (zstd)"].parent
    plain["MCAP (uncompressed)"] = McapWriter(compression="none").write(imu_log(n), d / "u.mcap")
    for what, full in (("open_log", True), ("importer only", False)):
        rows = H.compare(
            [
                H.Contender(label, lambda p=plain[label], f=full: ours(p, f), n, "msgs")
                for label in ("MCAP (zstd)", "MCAP (uncompressed)", "ROS 2 mcap storage")
            ],
            repeat=repeat,
            warmup=warmup,
        )
        H.print_comparison(rows, title=f"\nROS 2 mcap storage against plain MCAP ({what})")


def speed(
    files: dict[str, Path], n: int, repeat: int, warmup: int
) -> list[tuple[str, list[H.Timing]]]:
    """Per file, every reader of it timed with the same warm-up and repeats."""
    out = []
    for label, path in files.items():
        if label == "MCAP (zstd)":
            stock = same_output_mcap
            bare = H.Contender("bare mcap + mcap_ros2", lambda p=path: bare_mcap(p))
            same = "same output: mcap + rosbags"
        else:
            stock = same_output_rosbags
            bare = H.Contender("bare rosbags AnyReader", lambda p=path: bare_rosbags(p))
            same = "same output: rosbags"
        check_same_output(path, stock)
        contenders = [
            H.Contender("flightlog open_log", lambda p=path: ours(p)),
            H.Contender("flightlog importer only", lambda p=path: ours(p, full=False)),
            H.Contender("flightlog, generic decode", lambda p=path: generic_decode(p)),
            bare,
            H.Contender(same, lambda p=path, f=stock: f(p)),
        ]
        for c in contenders:  # every reader reads every message
            got = c.fn()
            count = len(got[0]) if isinstance(got, tuple) else got
            assert count == n, (label, c.name, count)
        contenders = [H.Contender(c.name, c.fn, n, "msgs") for c in contenders]
        out.append((label, H.compare(contenders, repeat=repeat, warmup=warmup)))
    return out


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
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--big-gb", type=float, default=1.0)
    ap.add_argument("--big-dir", type=Path, default=Path("/tmp/flightlog_bench"))
    ap.add_argument("--skip-big", action="store_true")
    ap.add_argument("--no-peers", action="store_true", help="skip the stock-library tables")
    B.add_argument(ap)
    ap.add_argument("--measure", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure is not None:
        print(json.dumps(measure(args.measure)))
        return
    with H.session("IMU import speed and memory (bench_import.py)"):
        run(args)


def run(args: argparse.Namespace) -> None:
    """Print the speed tables, then (unless ``--skip-big``) the memory table."""
    print(
        f"IMU import speed, {args.messages:,} messages per file, median of {args.repeat} "
        f"runs after {args.warmup} warm-up, readers interleaved"
    )
    base = B.start(args, "bench_import")
    with tempfile.TemporaryDirectory(prefix="bench_import.") as tmp:
        files = write_files(Path(tmp), args.messages)
        previous_vs_now(files, args.messages, base, args.repeat, args.warmup)
        if base is not None:
            base.close()
        storage_vs_plain(files, args.messages, args.repeat, args.warmup)
        if not args.no_peers:
            print("\nflightlog against the stock libraries (this tree)")
            for label, timings in speed(files, args.messages, args.repeat, args.warmup):
                H.print_comparison(timings, title=f"\n{label}")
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
