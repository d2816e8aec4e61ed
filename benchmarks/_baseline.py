"""The same measurement on a previous revision, side by side with this tree ("previous" / "now").

Issue 16 asks that every benchmark print the figure it improves next to the figure
before the change, measured in the same run (the machine is shared: two runs an hour
apart measure the load as much as the code).  This module gives a benchmark that:

* :func:`export` writes a revision's tracked files (``git archive REV``) into a
  temporary folder, once per run;
* :class:`Baseline` starts one Python process with that folder first on
  ``sys.path`` (and on ``PYTHONPATH``, for the Dask workers it may start), which
  imports the *current* benchmark module (so both sides run the same measurement
  code) and then answers requests: build a case, call it once and report the
  time it took, inside that process;
* :func:`compare` runs the ``now`` cases in this process and the ``previous`` ones
  in the child, with one warm-up and one repeat count, interleaving the repeats
  (previous, now, previous, now ...) so that a change of load falls on both alike,
  and returns :class:`_harness.Timing` s for :func:`_harness.print_comparison`.

A *case* is a function of the benchmark module, ``case_NAME(**kw) -> (fn, count)``,
that sets its work up (untimed) and returns the call to time and the units of work
one call does (``None``: no rate).  It must use only APIs both revisions have.

The baseline revision: ``--baseline REV`` (:func:`add_argument`), else
``FLIGHTLOG_BASELINE``, else the merge-base of ``HEAD`` with ``main``; when that is
``HEAD`` itself (a benchmark run on main) it is :data:`ISSUE16_START`, the main
commit issue 16's closed-loop work started from.  ``--baseline none`` measures
this tree alone.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

import _harness as H

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
ISSUE16_START = "4eaaef8986b9e3d8f03ab8c547c4dacca1c79521"
"""main when issue 16's closed-loop and sweep work began (the default baseline on main)."""
TREE_ENV = "FLIGHTLOG_BENCH_TREE"

Case = Callable[..., tuple[Callable[[], object], float | None]]


def code_root() -> Path:
    """The source tree this process measures: the baseline's export in a child, else the repo."""
    return Path(os.environ.get(TREE_ENV) or REPO)


def use_code_root() -> Path:
    """Put :func:`code_root` first on ``sys.path`` (call before importing the packages)."""
    root = code_root()
    sys.path.insert(0, str(root))
    return root


def _git(*args: str) -> str:
    out = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=True)
    return out.stdout.strip()


def default_revision() -> str:
    """``FLIGHTLOG_BASELINE``, else merge-base(HEAD, main), else :data:`ISSUE16_START`."""
    env = os.environ.get("FLIGHTLOG_BASELINE")
    if env:
        return env
    head = _git("rev-parse", "HEAD")
    try:
        base = _git("merge-base", "HEAD", "main")
    except subprocess.CalledProcessError:
        return ISSUE16_START
    return ISSUE16_START if base == head else base


def add_argument(ap: argparse.ArgumentParser) -> None:
    """``--baseline REV`` on a benchmark's command line."""
    ap.add_argument(
        "--baseline",
        default=None,
        help="git revision measured as 'previous' beside this tree (default: the merge-base "
        "with main, or issue 16's starting commit when run on main; 'none': skip it)",
    )


def export(rev: str) -> Path:
    """``git archive REV`` into a temporary folder (removed at exit); return the folder."""
    dest = Path(tempfile.mkdtemp(prefix="flightlog-baseline-"))
    atexit.register(shutil.rmtree, dest, ignore_errors=True)
    archive = subprocess.run(["git", "archive", "--format=tar", rev], cwd=REPO,
                             capture_output=True, check=True)  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive.stdout, check=True)
    return dest


class Baseline:
    """A child process measuring cases of ``module`` on revision ``rev`` (see the module doc)."""

    def __init__(self, rev: str, module: str) -> None:
        self.rev = _git("rev-parse", "--short", rev)
        self.tree = export(rev)
        env = dict(os.environ)
        env[TREE_ENV] = str(self.tree)
        env["PYTHONPATH"] = os.pathsep.join([str(self.tree), str(HERE)])
        self.proc = subprocess.Popen(
            [sys.executable, "-u", str(HERE / "_baseline.py"), "--serve", module],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, text=True, cwd=self.tree,
        )  # fmt: skip
        atexit.register(self.close)
        where = self._ask({"op": "where"})["file"]
        if not str(where).startswith(str(self.tree)):
            raise RuntimeError(f"baseline child imports the packages from {where}, not the export")

    def _ask(self, msg: dict[str, Any]) -> dict[str, Any]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(json.dumps(msg) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"baseline child ({self.rev}) died; see its stderr above")
        reply: dict[str, Any] = json.loads(line)
        if "error" in reply:
            raise RuntimeError(f"baseline child ({self.rev}): {reply['error']}")
        return reply

    def case(self, key: str, case: str, kw: dict[str, Any]) -> float | None:
        """Set up ``case(**kw)`` of the module in the child as ``key``; return its count."""
        reply = self._ask({"op": "case", "key": key, "case": case, "kw": kw})
        count: float | None = reply["count"]
        return count

    def call(self, key: str) -> float:
        """Call case ``key`` once in the child; the wall time it took there [s]."""
        return float(self._ask({"op": "call", "key": key})["t"])

    def close(self) -> None:
        """End the child (idempotent)."""
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            self.proc.wait(timeout=60)


def start(args: argparse.Namespace, module: str) -> Baseline | None:
    """The :class:`Baseline` of ``args.baseline`` (None for ``none``), announced on stdout."""
    rev = args.baseline or default_revision()
    if rev.lower() == "none":
        return None
    base = Baseline(rev, module)
    print(f"previous: revision {base.rev}, exported to {base.tree} (measured in its own process)")
    return base


def _timed(fn: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def compare(
    cases: Sequence[tuple[str, Case, dict[str, Any]]],
    base: Baseline | None,
    *,
    repeat: int,
    warmup: int,
    unit: str = "",
) -> dict[str, list[H.Timing]]:
    """Each ``(name, case, kw)``: ``[previous, now]`` timings (``[now]`` without a baseline).

    Every call is timed inside the process that makes it (no messaging in the figure);
    the sides alternate which goes first from one repeat to the next.
    """
    now = {name: case(**kw) for name, case, kw in cases}
    counts = {name: base.case(name, case.__name__, kw) for name, case, kw in cases} if base else {}
    times: dict[tuple[str, str], list[float]] = {}
    for i in range(warmup + repeat):
        for name, _, _ in cases:
            sides: list[tuple[str, Callable[[], float]]] = [
                ("now", lambda n=name: _timed(now[n][0]))
            ]
            if base is not None:
                sides.append(("previous", lambda n=name, b=base: b.call(n)))
            for side, run in sides[:: 1 if i % 2 else -1]:
                t = run()
                if i >= warmup:
                    times.setdefault((name, side), []).append(t)
    out: dict[str, list[H.Timing]] = {}
    for name, _, _ in cases:
        rows = [H.from_times("now", times[(name, "now")], now[name][1], unit)]
        if base is not None:
            rows.insert(0, H.from_times("previous", times[(name, "previous")], counts[name], unit))
        out[name] = rows
    return out


def _serve(module: str) -> None:
    """The child's loop: JSON requests on stdin, one JSON reply per line on the real stdout."""
    proto: IO[str] = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)  # anything the measured code prints goes to stderr
    sys.stdout = sys.stderr
    use_code_root()
    mod = importlib.import_module(module)
    built: dict[str, Callable[[], object]] = {}
    for line in sys.stdin:
        msg = json.loads(line)
        try:
            if msg["op"] == "where":
                import controller

                reply: dict[str, Any] = {"file": controller.__file__}
            elif msg["op"] == "case":
                fn, count = getattr(mod, msg["case"])(**msg["kw"])
                built[msg["key"]] = fn
                reply = {"count": count}
            else:
                reply = {"t": _timed(built[msg["key"]])}
        except Exception as err:  # reported to the parent, which raises it
            reply = {"error": f"{type(err).__name__}: {err}"}
        proto.write(json.dumps(reply) + "\n")


if __name__ == "__main__" and sys.argv[1:2] == ["--serve"]:
    _serve(sys.argv[2])
