"""ArduPilot DataFlash import speed: flightlog against pymavlink's own message loop (issue 16).

The target: a DataFlash import at least 5 x pymavlink's ``DFReader_binary``
``recv_msg()`` loop over every message of the same file.  Measured side by
side, in one process, alternating, on each file:

* ``pymavlink loop`` -- ``DFReader_binary(path)`` (its indexing included) and
  ``recv_msg()`` until the end: every record becomes a ``DFMessage``;
* ``flightlog reader, every type`` -- :func:`open_dataflash` and the columns of
  *every* message type decoded (the same work as pymavlink's loop, as arrays);
* ``flightlog open_log`` -- what users get: the streams in SI/ENU/FLU, events,
  parameters, metadata and the gravity self-test.

Each figure is the median of ``--repeat`` runs after one warm-up run.  With
``--cold`` each contender also runs once in a fresh interpreter (imports,
numba's cache and first calls included), as a command-line user meets it.
The machine may be shared: the figures are noisy; compare within one run.

Files: the real logs in ``../shared/real_logs/ardupilot`` (or
``$FLIGHTLOG_REAL_LOGS/ardupilot``), or those given.  ``--big N`` adds the
largest of them concatenated N times (a long log of real records; its clock
restarts N times, which pymavlink does not mind and flightlog sorts).

The real tlogs follow (no target there: flightlog reads them through pymavlink's
own loop, so the figure shows what the conversion adds to it).

Run: ``.venv/bin/python benchmarks/bench_dataflash.py [--cold] [--big 20]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
REAL = Path(os.environ.get("FLIGHTLOG_REAL_LOGS", REPO.parent / "shared" / "real_logs"))
# each contender imports what it needs, so a cold run pays only its own imports


def pymavlink_loop(path: Path) -> int:
    """pymavlink's reader over every message; returns the count."""
    from pymavlink import DFReader

    reader = DFReader.DFReader_binary(str(path))
    n = 0
    while reader.recv_msg() is not None:
        n += 1
    reader.close()
    return n


def tlog_loop(path: Path) -> int:
    """pymavlink's tlog reader over every message (as SOURCES.md counted them)."""
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    n = 0
    while conn.recv_msg() is not None:
        n += 1
    conn.close()
    return n


def reader_every_type(path: Path) -> int:
    """flightlog's reader with every message type decoded; returns the count."""
    from flightlog.importers.ardupilot.importer import open_dataflash

    df = open_dataflash(path)
    for name in df.counts:
        df.columns(name)
        df.time_us(name)
    return sum(df.counts.values())


def import_log(path: Path) -> int:
    """flightlog's full import; returns the IMU samples."""
    from flightlog.importers import ImportOptions, open_log

    log = open_log(path, ImportOptions(progress=False))
    return len(log["imu"]) if "imu" in log else 0


CONTENDERS: dict[str, Callable[[Path], int]] = {
    "pymavlink loop": pymavlink_loop,
    "flightlog reader, every type": reader_every_type,
    "flightlog open_log": import_log,
}


def timed(fn: Callable[[Path], int], path: Path) -> float:
    start = time.perf_counter()
    fn(path)
    return time.perf_counter() - start


def warm(path: Path, repeat: int) -> dict[str, float]:
    """Median seconds per contender, runs alternating, after one warm-up of each."""
    runs: dict[str, list[float]] = {name: [] for name in CONTENDERS}
    for fn in CONTENDERS.values():
        fn(path)
    for _ in range(repeat):
        for name, fn in CONTENDERS.items():
            runs[name].append(timed(fn, path))
    return {name: statistics.median(v) for name, v in runs.items()}


def cold(path: Path, name: str) -> float:
    """Wall-clock seconds of one contender in a fresh interpreter (imports included)."""
    here = str(Path(__file__).parent)
    code = (
        "import sys, time; t = time.perf_counter(); "
        f"from pathlib import Path; sys.path.insert(0, {here!r}); "
        f"import bench_dataflash as b; b.CONTENDERS[{name!r}](Path({str(path)!r})); "
        "print(time.perf_counter() - t)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="*", type=Path, help="DataFlash .bin files (default: real logs)")
    p.add_argument("--repeat", type=int, default=5, help="timed runs per contender (median)")
    p.add_argument("--cold", action="store_true", help="also time each once in a fresh process")
    p.add_argument("--big", type=int, default=0, help="add the largest file concatenated N times")
    args = p.parse_args()
    files = args.files or sorted((REAL / "ardupilot").glob("*.[bB][iI][nN]"))
    if not files:
        sys.exit(f"no DataFlash files (looked in {REAL / 'ardupilot'})")
    tmp = tempfile.TemporaryDirectory()
    if args.big:
        biggest = max(files, key=lambda f: f.stat().st_size)
        big = Path(tmp.name) / f"{biggest.stem}_x{args.big}.bin"
        big.write_bytes(biggest.read_bytes() * args.big)
        files = [*files, big]
    print(f"median of {args.repeat} (noisy: the machine may be shared); ratio = pymavlink / ours")
    head = f"{'file':<40} {'MB':>6} {'messages':>9} "
    print(
        head
        + " ".join(f"{n:>30}" for n in CONTENDERS)
        + f" {'ratio reader':>13} {'ratio open_log':>15}"
    )
    for f in files:
        n = reader_every_type(f)
        w = warm(f, args.repeat)
        base = w["pymavlink loop"]
        cells = " ".join(f"{w[n_] * 1e3:>27.1f} ms" for n_ in CONTENDERS)
        print(
            f"{f.name[:40]:<40} {f.stat().st_size / 1e6:>6.2f} {n:>9} {cells} "
            f"{base / w['flightlog reader, every type']:>12.1f}x "
            f"{base / w['flightlog open_log']:>14.1f}x"
        )
        if args.cold:
            c = {name: cold(f, name) for name in CONTENDERS}
            cells = " ".join(f"{c[n_] * 1e3:>27.1f} ms" for n_ in CONTENDERS)
            print(
                f"{'  cold, fresh process':<40} {'':>6} {'':>9} {cells} "
                f"{c['pymavlink loop'] / c['flightlog reader, every type']:>12.1f}x "
                f"{c['pymavlink loop'] / c['flightlog open_log']:>14.1f}x"
            )
    tlogs = sorted((REAL / "ardupilot").glob("*.tlog")) if not args.files else []
    if tlogs:
        print("\nMAVLink tlogs (no target: flightlog reads them through pymavlink's own loop)")
        for f in tlogs:
            runs: dict[str, list[float]] = {"pymavlink loop": [], "flightlog open_log": []}
            for _ in range(max(1, args.repeat // 2)):
                runs["pymavlink loop"].append(timed(tlog_loop, f))
                runs["flightlog open_log"].append(timed(import_log, f))
            med = {k: statistics.median(v) for k, v in runs.items()}
            print(
                f"{f.name[:40]:<40} {f.stat().st_size / 1e6:>6.2f} "
                f"pymavlink loop {med['pymavlink loop'] * 1e3:8.1f} ms, "
                f"flightlog open_log {med['flightlog open_log'] * 1e3:8.1f} ms, "
                f"ratio {med['pymavlink loop'] / med['flightlog open_log']:.2f}x"
            )
    tmp.cleanup()


if __name__ == "__main__":
    main()
