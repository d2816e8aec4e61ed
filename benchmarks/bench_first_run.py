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

Previous and now (issue 27): each case is run on this tree and on a baseline
revision (``--baseline REV``, default the merge-base with main, see :mod:`_baseline`;
``none``: this tree alone), exported by ``git archive`` and run from its own folder,
the two alternating, and printed one above the other; above them the figures issue 27
recorded on main before its compile-time work (:data:`RECORDED`, labelled
``recorded``: not measured in this run).  Targets (issue 27): the README replay's
compile <= 4 s CPU, the first closed-loop replay's <= 10 s.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import _baseline as B
import _harness as H

REPO = Path(__file__).resolve().parents[1]

RECORDED = {
    "README replay (open loop + report)": (7.9, 43, "-"),
    "closed-loop replay": (31.0, 122, "two functions"),
}
"""Issue 27's table (main ``9512b50``, idle machine): cold compile CPU [s], functions compiled,
functions compiled for more than one signature.  Printed as ``recorded``, never re-measured."""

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
import controller
print(json.dumps({
    "code": code,
    "tree": controller.__file__,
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


def run_case(
    args: list[str], env: dict[str, str], tmp: Path, tree: Path = REPO
) -> dict[str, object]:
    """One fresh process in ``tree`` with the environment ``env``; the child's figures."""
    env = {**env, "MPLBACKEND": "Agg"}
    if tree != REPO:  # the baseline's export, first on the path (ahead of the editable install)
        env["PYTHONPATH"] = str(tree)
    argv = [sys.executable, "-c", CHILD, *(a.format(tmp=tmp) for a in args)]
    proc = subprocess.run(argv, cwd=tree, env=env, capture_output=True, text=True, check=False)
    line = proc.stderr.strip().splitlines()[-1]
    result: dict[str, object] = json.loads(line)
    if not str(result["tree"]).startswith(str(tree)):
        raise RuntimeError(f"the child imported {result['tree']}, not the tree {tree}")
    return result


def _row(name: str, side: str, label: str, r: dict[str, object]) -> str:
    compiled = f"{r['compile_wall']:>10.2f} s {r['compile_cpu']:>9.2f} s"
    return (
        f"{name:36} {side:9} {label:5} {compiled} "
        f"{r['wall']:>8.2f} s {r['cpu']:>7.2f} s {r['functions']:>4}  "
        f"{', '.join(r['multi_signature']) or '-'}"  # type: ignore[arg-type]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="cold/warm pairs per case and side")
    ap.add_argument("--case", choices=sorted(CASES), action="append", help="default: all")
    B.add_argument(ap)
    args = ap.parse_args()
    rev = args.baseline or B.default_revision()
    sides: list[tuple[str, Path]] = [("now", REPO)]
    with H.session("first run: cold and warm kernel cache, fresh processes"):
        if rev.lower() != "none":
            short = B._git("rev-parse", "--short", rev)
            sides.insert(0, ("previous", B.export(rev)))
            print(f"previous: revision {short}, exported to {sides[0][1]}; now: this tree")
        head = f"{'case':36} {'side':9} {'cache':5} {'compile wall':>12} {'compile cpu':>11} "
        print(head + f"{'total wall':>10} {'total cpu':>9} {'fns':>4}  multi-signature")
        for name in args.case or list(CASES):
            cpu, fns, multi = RECORDED[name]
            print(f"{name:36} {'recorded':9} {'cold':5} {'':>12} {cpu:>9.2f} s "
                  f"{'':>10} {'':>9} {fns:>4}  {multi}   (issue 27, main 9512b50)")  # fmt: skip
            for i in range(args.repeat):
                order = sides if i % 2 == 0 else sides[::-1]  # alternate who goes first
                for side, tree in order:
                    with H.scratch_cache() as env, tempfile.TemporaryDirectory() as tmp:
                        for label in ("cold", "warm"):  # the second run reads what the first wrote
                            r = run_case(CASES[name], env, Path(tmp), tree)
                            print(_row(name, side, label, r), flush=True)


if __name__ == "__main__":
    main()
