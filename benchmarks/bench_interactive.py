"""Size and open time of ``interactive.html`` for a 10-minute 1 kHz replay.

Not a test: prints what it measured.  Usage::

    .venv/bin/python benchmarks/bench_interactive.py [--minutes 10] [--rate 1000] [--runs 3]

The log is the one :mod:`bench_replay` makes (:func:`bench_replay.make_log`:
throws back to back with sensor noise, written as MCAP).  It is replayed in
this process, then the page is written (:func:`flightlog.report.interactive.render.
write_interactive`, timed) and opened ``--runs`` times from ``file://`` in
headless Chromium (``/usr/bin/chromium`` driven by Playwright, a fresh page
each time).  Open time is the page's own ``data-rendered`` stamp: milliseconds
from the start of navigation until every plot has drawn for the first time
(BokehJS's document-idle signal); beside it the main-thread CPU time of
the page's renderer until then (Chromium's ``ThreadTime`` metric), which a
busy machine inflates less than the wall time.  Then it zooms onto the first free fall and
times until the page shows its samples (the level swap of the zoom callback).

Targets (issue 14): file under 25 MB, open in under 3 s.  The machine is
shared: the load average is printed beside the times.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

import _harness as H  # noqa: E402  (before anything that imports numba: its temporary cache)

TARGET_MB = 25.0
TARGET_OPEN_S = 3.0


def build(log: Path, out: Path) -> tuple[Path, float, int]:
    """Replay ``log`` and write its interactive page; path, seconds to write, ticks."""
    from flightlog.importers import ImportOptions
    from flightlog.report.context import ReportContext
    from flightlog.report.interactive.render import write_interactive
    from flightlog.report.sources import replay_run
    from flightlog.run.replay import replay

    run = replay_run(replay(log, None, ImportOptions(progress=False)))
    ctx = ReportContext((run,))
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    page = write_interactive(ctx, out, "bench")
    return page, time.perf_counter() - t0, len(run.trace)


def open_times(page: Path, runs: int) -> tuple[list[float], list[float], float | None, str]:
    """Per fresh load: the open-time stamp [s] and the page's main-thread CPU time [s] until
    then; the zoom-to-samples time [s] and the status line after it."""
    from tests.browser.browser import RENDER_TIMEOUT_MS, launch

    stamps: list[float] = []
    cpu: list[float] = []
    zoom_s: float | None = None
    status = ""
    with launch() as browser:
        for i in range(runs):
            pg = browser.new_page()
            errors: list[str] = []
            pg.on("console", lambda m, e=errors: e.append(m.text) if m.type == "error" else None)
            cdp = pg.context.new_cdp_session(pg)
            cdp.send("Performance.enable")
            pg.goto(page.resolve().as_uri())
            pg.wait_for_selector("body[data-rendered]", timeout=RENDER_TIMEOUT_MS)
            stamps.append(float(pg.evaluate("document.body.dataset.rendered")) / 1000.0)
            metrics = {m["name"]: m["value"] for m in cdp.send("Performance.getMetrics")["metrics"]}
            cpu.append(float(metrics["ThreadTime"]))
            if errors:
                print(f"console errors: {errors}")
            if i == runs - 1:
                t0 = time.perf_counter()
                pg.click("button:has-text('first free fall')")
                pg.wait_for_function(
                    "document.getElementById('fl-status').textContent.includes('samples')"
                )
                zoom_s = time.perf_counter() - t0
                status = pg.evaluate("document.getElementById('fl-status').textContent")
            pg.close()
    return stamps, cpu, zoom_s, status


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=1000.0, help="IMU rate [Hz]")
    ap.add_argument("--runs", type=int, default=3, help="page loads to time")
    ap.add_argument("--keep", type=Path, help="keep the log and page in this directory")
    args = ap.parse_args()
    work = args.keep or Path(tempfile.mkdtemp(prefix="flightlog-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    with H.session("interactive.html of a long replay: size and open time"):
        _run(args, work)


def _run(args: argparse.Namespace, work: Path) -> None:
    """Make the log and the page, open it; print the figures."""
    from bench_replay import make_log

    try:
        log, note = make_log(work, args.minutes, args.rate)
        print(f"input: {args.minutes:g} min at {args.rate:g} Hz, {note}")
        page, secs, ticks = build(log, work / "report")
        mb = page.stat().st_size / 1e6
        print(f"page: {mb:.1f} MB for {ticks} ticks, written in {secs:.2f} s")
        stamps, cpu, zoom_s, status = open_times(page, args.runs)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        shown = ", ".join(f"{s:.2f}" for s in stamps)
        print(
            f"open (navigation start to every plot drawn): median {statistics.median(stamps):.2f} s"
            f" of {len(stamps)} loads ({shown} s); 1-min load average {load:.2f} on "
            f"{os.cpu_count()} cores"
        )
        print(
            f"renderer main-thread CPU time until then (less sensitive to the load): median "
            f"{statistics.median(cpu):.2f} s ({', '.join(f'{c:.2f}' for c in cpu)} s)"
        )
        if zoom_s is not None:
            print(
                f"zoom onto the first free fall until its samples show: {zoom_s:.2f} s ({status})"
            )
        ok = mb < TARGET_MB and statistics.median(stamps) < TARGET_OPEN_S
        print(
            f"targets (< {TARGET_MB:g} MB, open < {TARGET_OPEN_S:g} s) {'met' if ok else 'NOT met'}"
        )
        if args.keep:
            print(f"kept in {work}")
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
