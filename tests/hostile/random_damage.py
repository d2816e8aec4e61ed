"""Seeded random damage of every sample format, and what ``flightlog info`` makes of it.

Run it as a script (it is not collected by pytest; ``test_random_damage.py``
runs a handful of its cases)::

    .venv/bin/python -m tests.hostile.random_damage --cases 200

For each format a good sample (``sample_logs/failed-low-release.*``, written by
flightlog's own writers) is damaged ``--cases`` times, each damage drawn from
``random.Random(f"{seed}:{format}:{case}")`` (a byte flip, a run of random or
0xFF bytes, a huge little-endian integer written over a field, a cut, a
deleted or repeated range; for CSVs also text edits such as an ``inf``, a
nanosecond time or an extra text column; for ROS 2 bags the storage file or
``metadata.yaml``).  Each case is imported in a forked child (address-space and
wall-clock limits) the way ``flightlog info`` does (``open_log``, ``describe``,
``format_text``) and classified:

``intact``      read, every stream as long as in the good file;
``warned``      read with fewer samples and a warning the good file does not have;
``silent``      read with fewer samples and no new warning (silent loss);
``uncounted``   a CSV read with fewer rows: it declares no count, so deleted rows cannot
                be noticed (only their time gap, which ``info`` lists);
``clean``       a :class:`FlightlogError` whose message names the file (and no numpy repr);
``bad-message`` a :class:`FlightlogError` that does not name the file or shows a numpy repr;
``traceback``   any other exception (or the child died);
``hang``        the child passed the wall-clock limit.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import random
import re
import resource
import shutil
import signal
import struct
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"
BASE = "failed-low-release"
FORMATS = ("mcap", "bag", "ros2", "ros2-mcap", "csv")
BAD_CLASSES = ("silent", "bad-message", "traceback", "hang")
NUMPY_REPR = re.compile(r"np\.(float|int|uint|bool|str)\w*\(")

Damage = Callable[[bytearray, random.Random], str]


def _offset(data: bytearray, rng: random.Random) -> int:
    return rng.randrange(len(data)) if data else 0


def flip(data: bytearray, rng: random.Random) -> str:
    n = rng.randint(1, 8)
    offs = [_offset(data, rng) for _ in range(n)]
    for o in offs:
        data[o] ^= 1 << rng.randrange(8)
    return f"flip {n} bits at {offs[:3]}"


def noise_run(data: bytearray, rng: random.Random) -> str:
    o, n = _offset(data, rng), rng.randint(4, 256)
    fill = bytes([0xFF]) * n if rng.random() < 0.3 else rng.randbytes(n)
    data[o : o + n] = fill[: len(data) - o]
    return f"overwrite {n} bytes at {o}"


def big_int(data: bytearray, rng: random.Random) -> str:
    o = _offset(data, rng)
    value = rng.choice([2**40, 2**63 - 1, 2**63 + 5, 2**64 - 1, 2**32 - 1, 2**31])
    width = 8 if value >= 2**32 else 4
    raw = struct.pack("<Q" if width == 8 else "<I", value)
    data[o : o + width] = raw[: len(data) - o]
    return f"write {value} at {o}"


def cut(data: bytearray, rng: random.Random) -> str:
    o = rng.randrange(1, max(len(data), 2))
    del data[o:]
    return f"cut at {o}"


def delete(data: bytearray, rng: random.Random) -> str:
    o, n = _offset(data, rng), rng.randint(1, 4096)
    del data[o : o + n]
    return f"delete {n} bytes at {o}"


def repeat(data: bytearray, rng: random.Random) -> str:
    o, n = _offset(data, rng), rng.randint(1, 4096)
    data[o:o] = data[o : o + n]
    return f"repeat {n} bytes at {o}"


BYTE_DAMAGES: tuple[Damage, ...] = (flip, flip, noise_run, big_int, big_int, cut, delete, repeat)


def _text_damage(text: str, rng: random.Random, csv: bool = True) -> tuple[str, str]:
    lines = text.split("\n")
    i = rng.randrange(1, max(len(lines) - 1, 2))
    kind = rng.randrange(7) if csv else rng.choice([3, 5, 6])
    if kind == 0:
        cells = lines[i].split(",")
        j = rng.randrange(len(cells))
        cells[j] = rng.choice(["inf", "-inf", "nan", "", "x", "1e400", "9" * 30])
        lines[i] = ",".join(cells)
        return "\n".join(lines), f"cell {j} of line {i}: {cells[j]!r}"
    if kind == 1:
        out = [ln + (",frame_id" if k == 0 else ",base_link") for k, ln in enumerate(lines) if ln]
        return "\n".join(out) + "\n", "extra text column"
    if kind == 2:
        out = []
        for k, ln in enumerate(lines):
            if k and ln:
                t, _, rest = ln.partition(",")
                ln = f"{round(float(t) * 1e9) + 1_700_000_000_000_000_000},{rest}"
            out.append(ln)
        return "\n".join(out), "times in integer nanoseconds"
    if kind == 3:
        del lines[i : i + rng.randint(1, 50)]
        return "\n".join(lines), f"delete lines from {i}"
    if kind == 4:
        lines[0] = lines[0].replace(rng.choice(lines[0].split(",")), "t", 1)
        return "\n".join(lines), "header renamed"
    data = bytearray(text.encode())
    how = rng.choice(BYTE_DAMAGES)(data, rng)
    return data.decode("utf-8", "replace"), how


def damage(fmt: str, good: Path, work: Path, rng: random.Random) -> tuple[Path, str]:
    """Copy the good ``fmt`` sample into ``work`` and damage it; (path to import, what)."""
    dst = work / good.name
    if good.is_dir():
        shutil.copytree(good, dst)
        storage = next(p for p in dst.iterdir() if p.suffix in (".db3", ".mcap"))
        if rng.random() < 0.25:
            meta = dst / "metadata.yaml"
            text = meta.read_text()
            nums = list(re.finditer(r"(message_count|nanoseconds\w*): (\d+)", text))
            if nums and rng.random() < 0.6:
                m = rng.choice(nums)
                big = rng.choice(["1099511627776", "18446744073709551615", "-5", "nan"])
                meta.write_text(text[: m.start(2)] + big + text[m.end(2) :])
                return dst, f"metadata.yaml {m.group(1)} = {big}"
            text2, how = _text_damage(text, rng, csv=False)
            meta.write_text(text2)
            return dst, f"metadata.yaml: {how}"
        data = bytearray(storage.read_bytes())
        how = rng.choice(BYTE_DAMAGES)(data, rng)
        storage.write_bytes(bytes(data))
        return dst, f"{storage.name}: {how}"
    if fmt == "csv":
        text, how = _text_damage(good.read_text(), rng)
        dst.write_text(text)
        return dst, how
    data = bytearray(good.read_bytes())
    how = rng.choice(BYTE_DAMAGES)(data, rng)
    dst.write_bytes(bytes(data))
    return dst, how


def _import(path: Path) -> dict[str, object]:
    """What ``flightlog info`` does, in this process."""
    from controller.errors import FlightlogError
    from flightlog.importers import ImportOptions, open_log
    from flightlog.run.info import describe, format_text

    try:
        log = open_log(path, ImportOptions(progress=False))
        format_text(describe(log))
        json.dumps(describe(log))
    except FlightlogError as err:
        return {"error": str(err), "kind": type(err).__name__}
    except BaseException as err:  # the point: anything else is a traceback
        frames = traceback.extract_tb(err.__traceback__)
        ours = [f for f in frames if "/flightlog/" in f.filename or "/cli/" in f.filename]
        shown = ours[-1:] + frames[-1:]
        where = " <- ".join(f"{Path(f.filename).name}:{f.lineno}" for f in shown)
        return {"crash": f"{type(err).__name__}: {str(err)[:160]}", "where": where}
    return {
        "counts": {k: len(v) for k, v in log.streams.items()},
        "warnings": list(log.metadata.warnings),
    }


def run_case(path: Path, timeout: float, memory: int) -> dict[str, object]:
    """Import ``path`` in a forked child with limits; its result, or hang/died."""
    rfd, wfd = os.pipe()
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:  # child
        os.close(rfd)
        code = 0
        try:
            warnings.simplefilter("ignore")  # as the CLI: warnings are lines, not errors
            resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
            out = json.dumps(_import(path)).encode()
            with os.fdopen(wfd, "wb") as fh:
                fh.write(out)
        except BaseException:
            code = 3
        os._exit(code)
    os.close(wfd)
    chunks: list[bytes] = []
    deadline = start + timeout
    status = None
    with os.fdopen(rfd, "rb", buffering=0) as fh:
        os.set_blocking(fh.fileno(), False)
        while True:
            try:
                b = fh.read(65536)
            except BlockingIOError:
                b = None
            if b:
                chunks.append(b)
            done, st = os.waitpid(pid, os.WNOHANG)
            if done:
                status = st
                rest = fh.read()
                if rest:
                    chunks.append(rest)
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return {"hang": f"over {timeout:g} s"}
            time.sleep(0.005)
    seconds = time.monotonic() - start
    if not chunks:
        return {"crash": f"child died (status {status})", "where": "?", "seconds": seconds}
    result: dict[str, object] = json.loads(b"".join(chunks))
    result["seconds"] = seconds
    return result


def classify(result: dict[str, object], path: Path, good: dict[str, object], fmt: str = "") -> str:
    """One of the classes of the module docstring."""
    if "hang" in result:
        return "hang"
    if "crash" in result:
        return "traceback"
    if "error" in result:
        msg = str(result["error"])
        return "bad-message" if path.name not in msg or NUMPY_REPR.search(msg) else "clean"
    counts = result["counts"]
    ref = good["counts"]
    assert isinstance(counts, dict) and isinstance(ref, dict)
    if all(counts.get(k, 0) >= n for k, n in ref.items()):
        return "intact"
    new = set(map(str, result["warnings"])) - set(map(str, good["warnings"]))  # type: ignore[call-overload]
    if new:
        return "warned"
    return "uncounted" if fmt == "csv" else "silent"


def run_format(
    fmt: str, cases: range, seed: int, tmp: Path, timeout: float = 30.0, memory: int = 3 << 30
) -> list[dict[str, object]]:
    """Damage the good ``fmt`` sample once per case and import each copy; one row per case."""
    good_path = SAMPLES / f"{BASE}.{fmt}"
    good = run_case(good_path, timeout, memory)
    assert "counts" in good, f"the good sample does not read: {good}"
    rows: list[dict[str, object]] = []
    for case in cases:
        rng = random.Random(f"{seed}:{fmt}:{case}")
        work = tmp / f"{fmt}-{case}"
        work.mkdir()
        path, how = damage(fmt, good_path, work, rng)
        result = run_case(path, timeout, memory)
        cls = classify(result, path, good, fmt)
        rows.append({"format": fmt, "case": case, "damage": how, "class": cls, **result})
        shutil.rmtree(work)
    return rows


def warm() -> None:
    """Import the importers once, before forking (each child then starts warm)."""
    for module in (
        "flightlog.importers.mcap.importer",
        "flightlog.importers.ros.bags",
        "flightlog.run.info",
    ):
        importlib.import_module(module)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--cases", type=int, default=200, help="damaged copies per format")
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--formats", default=",".join(FORMATS))
    ap.add_argument("--timeout", type=float, default=30.0, help="[s] per case")
    ap.add_argument("--memory", type=int, default=3 << 30, help="[B] address space per case")
    ap.add_argument("--show", default="silent,bad-message,traceback,hang", help="classes to list")
    ap.add_argument("--json", type=Path, help="write every case here")
    args = ap.parse_args(argv)
    warm()
    show = set(args.show.split(","))
    rows: list[dict[str, object]] = []
    all_bad = 0
    with tempfile.TemporaryDirectory(prefix="flightlog-damage-") as tmp:
        for fmt in args.formats.split(","):
            t0 = time.monotonic()
            got = run_format(
                fmt, range(args.cases), args.seed, Path(tmp), args.timeout, args.memory
            )
            rows += got
            counts = Counter(str(r["class"]) for r in got)
            for r in got:
                if r["class"] in show:
                    detail = r.get("crash") or r.get("error") or r.get("hang")
                    print(
                        f"{fmt} #{r['case']} [{r['class']}] {r['damage']}: {detail} "
                        f"{r.get('where', '')}",
                        file=sys.stderr,
                    )
            bad = sum(counts[c] for c in BAD_CLASSES)
            all_bad += bad
            print(
                f"{fmt:10s} {args.cases} cases in {time.monotonic() - t0:.0f} s: "
                + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
                + f"  -> {bad} bad"
            )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=str))
    print(f"total bad (silent, bad-message, traceback, hang): {all_bad}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
