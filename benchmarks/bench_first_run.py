"""First-run compile time: the README's replay in a fresh process with a cold kernel cache.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_first_run.py [--repeat 1]

Each case runs ``flightlog ARGS`` in a fresh interpreter, first with an empty
``NUMBA_CACHE_DIR`` (what a fresh install pays once), then again with the
cache it filled (every later run).  The child reports, from numba's compile
events, the wall and CPU time spent compiling this package's kernels and how
many functions were compiled for more than one signature, beside the
command's total wall and CPU time.  Target (issue 11): the first replay under
8 s of compile.  On a loaded machine wall times are inflated; the CPU times
are the steadier figure.  The cold caches come from :func:`_harness.scratch_cache`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import _harness as H

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import collections, json, sys, time
from numba.core import event as ev

stack, spent, sigs = [], [0.0, 0.0], collections.Counter()

class Listener(ev.Listener):
    def on_start(self, event):
        stack.append((time.perf_counter(), time.process_time()))

    def on_end(self, event):
        t0, c0 = stack.pop()
        fn = event.data["dispatcher"].py_func
        sigs[f"{fn.__module__}.{fn.__qualname__}"] += 1
        if not stack:
            spent[0] += time.perf_counter() - t0
            spent[1] += time.process_time() - c0

ev.register("numba:compile", Listener())
t0, c0 = time.perf_counter(), time.process_time()
from cli.main import main
code = main(sys.argv[1:])
mine = ("controller", "plant", "sim", "flightlog")
ours = {k: n for k, n in sigs.items() if k.split(".")[0] in mine}
print(json.dumps({
    "code": code,
    "wall": time.perf_counter() - t0,
    "cpu": time.process_time() - c0,
    "compile_wall": spent[0],
    "compile_cpu": spent[1],
    "functions": len(ours),
    "multi_signature": sorted(k for k, n in ours.items() if n > 1),
}), file=sys.stderr)
"""

CASES = {
    "README replay (open loop + report)": [
        "replay", "sample_logs/paper-test-1.mcap", "--report", "{tmp}/report", "--force",
    ],
    "closed-loop replay": ["replay", "sample_logs/paper-test-1.mcap", "--closed-loop"],
}  # fmt: skip


def run_case(args: list[str], env: dict[str, str], tmp: Path) -> dict[str, object]:
    """One fresh process with the environment ``env``; the child's figures."""
    env = {**env, "MPLBACKEND": "Agg"}
    argv = [sys.executable, "-c", CHILD, *(a.format(tmp=tmp) for a in args)]
    proc = subprocess.run(argv, cwd=REPO, env=env, capture_output=True, text=True, check=False)
    line = proc.stderr.strip().splitlines()[-1]
    result: dict[str, object] = json.loads(line)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="cold/warm pairs per case")
    args = ap.parse_args()
    with H.session("first run: cold and warm kernel cache, fresh processes"):
        head = f"{'case':36} {'cache':5} {'compile wall':>12} {'compile cpu':>11} "
        print(head + f"{'total wall':>10} {'total cpu':>9} {'fns':>4}  multi-signature")
        for name, case in CASES.items():
            for _ in range(args.repeat):
                with H.scratch_cache() as env, tempfile.TemporaryDirectory() as tmp:
                    for label in ("cold", "warm"):  # the second run reads what the first wrote
                        r = run_case(case, env, Path(tmp))
                        compiled = f"{r['compile_wall']:>10.2f} s {r['compile_cpu']:>9.2f} s"
                        print(
                            f"{name:36} {label:5} {compiled} "
                            f"{r['wall']:>8.2f} s {r['cpu']:>7.2f} s {r['functions']:>4}  "
                            f"{', '.join(r['multi_signature']) or '-'}"  # type: ignore[arg-type]
                        )


if __name__ == "__main__":
    main()
