"""Running a sweep: chunks out to the backend, finished chunks kept on disk, one table back.

Output directory layout::

    OUT/sweep.json            what ran: the sweep file's text, its digest, contenders
    OUT/chunks/chunk-00007.parquet   one finished work unit (kept for --resume)
    OUT/results.parquet       one row per (throw, contender): drawn parameters + outcome
    OUT/report/index.html     the envelope report (see flightlog.sweep.report)

A chunk is written (atomically) as soon as it finishes, so an interrupted sweep
loses only the chunks that were running; ``resume=True`` reuses every finished
chunk of the *same* sweep (same digest) and computes only the rest.  A worker
that dies mid-chunk costs only that chunk: the scheduler reruns it elsewhere.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd

from flightlog.errors import OutputError
from flightlog.fileio import MARKER, MARKER_TEXT, atomic_path, flightlog_made
from flightlog.progress import progress
from flightlog.sweep.backend import dask_client
from flightlog.sweep.feasible import check_feasible
from flightlog.sweep.spec import SweepSpec

ChunkFn = Callable[[SweepSpec, int], pd.DataFrame]


def chunk_path(out: Path, k: int) -> Path:
    """Where chunk ``k`` is kept."""
    return out / "chunks" / f"chunk-{k:05d}.parquet"


def _rerun_hint(spec: SweepSpec, out: Path) -> str:
    """Why ``out`` is refused without ``--resume``/``--force``, and which one to use."""
    try:
        same = json.loads((out / "sweep.json").read_text()).get("digest") == spec.digest()
    except (OSError, ValueError, AttributeError):
        same = False
    if same:
        done = sum(1 for k in range(spec.n_chunks) if chunk_path(out, k).is_file())
        return (
            f"holds this same sweep, {done} of {spec.n_chunks} chunk(s) finished: add --resume "
            "to continue it (--force deletes the finished chunks and starts over)"
        )
    return "exists and holds another sweep (--force replaces it; --resume needs the same sweep)"


def interrupted_hint(args: object) -> str:
    """What to tell a user who pressed Ctrl-C during a sweep (cli/main.py prints it)."""
    out = getattr(args, "out", None)
    return (
        f"the finished chunks are kept in {out}; run the same command with --resume to "
        "continue where it stopped"
    )


def _prepare(spec: SweepSpec, out: Path, resume: bool, force: bool) -> None:
    meta = out / "sweep.json"
    if out.exists() and any(out.iterdir()):
        if resume:
            if not meta.is_file():
                raise OutputError(out, "cannot resume: no sweep.json (not a sweep directory)")
            try:
                old = json.loads(meta.read_bytes())
            except (ValueError, OSError) as err:  # JSONDecodeError, UnicodeDecodeError
                raise OutputError(
                    meta, f"cannot resume: not a readable sweep record ({err}); use --force"
                ) from err
            if not isinstance(old, dict) or old.get("digest") != spec.digest():
                raise OutputError(out, "cannot resume: it holds a different sweep (digest differs)")
            _check_chunks(spec, out)
            return
        if not flightlog_made(out):
            raise OutputError(
                out, "holds files flightlog did not write; name a new or empty folder"
            )
        if not force:
            raise OutputError(out, _rerun_hint(spec, out))
        shutil.rmtree(out)
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text(MARKER_TEXT)
    with atomic_path(meta) as tmp:
        tmp.write_text(
            json.dumps(
                {
                    "digest": spec.digest(),
                    "throws": spec.throws,
                    "chunk": spec.chunk,
                    "seed": spec.seed,
                    "contenders": [c.label for c in spec.contenders],
                    "sweep_file": spec.source_text,
                    "created_unix": time.time(),
                },
                indent=1,
            )
        )


def _check_chunks(spec: SweepSpec, out: Path) -> None:
    """Every finished chunk of a sweep to resume reads (its Parquet footer), before any work."""
    import pyarrow.parquet as pq

    for k in range(spec.n_chunks):
        path = chunk_path(out, k)
        if not path.is_file():
            continue
        try:
            pq.read_metadata(path)
        except Exception as err:  # ArrowInvalid, OSError: a file cut short or overwritten
            reason = str(err).splitlines()[0] if str(err) else type(err).__name__
            raise OutputError(
                path, f"cannot resume: a damaged chunk ({reason}); remove it to compute it again"
            ) from err


def _store(out: Path, k: int, df: pd.DataFrame) -> None:
    with atomic_path(chunk_path(out, k)) as tmp:
        df.to_parquet(tmp, index=False)


class Pace:
    """The time estimate calibrated on this run: once the first round of chunks (one per
    worker) has finished, the measured throws per second give the time left, printed
    once.  The estimate before any work (:func:`check_feasible`) assumes a fixed rate and
    cannot know the machine's load or the kernels' first compilation."""

    def __init__(self, throws: int, first_round: int, show: bool) -> None:
        self.left, self.round, self.show = throws, first_round, show
        self.t0 = time.perf_counter()
        self.chunks = self.flown = 0
        self.said: str | None = None

    def done(self, throws: int) -> str | None:
        """Count a finished chunk of ``throws``; the line printed (once), or None."""
        self.left -= throws
        self.flown += throws
        self.chunks += 1
        if self.said is not None or self.chunks < self.round or self.left <= 0:
            return None
        elapsed = time.perf_counter() - self.t0
        rate = self.flown / elapsed if elapsed > 0 else float("inf")
        left = self.left / rate if rate > 0 else float("inf")
        span = f"{left:.0f} s" if left < 120 else f"{left / 60:.0f} min"
        self.said = f"sweep: measured {rate:.1f} throws/s on this run: about {span} left"
        if self.show:
            print(self.said, file=sys.stderr)
        return self.said


def run_sweep(
    spec: SweepSpec,
    out: Path,
    chunk_fn: ChunkFn,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    force: bool = False,
    show_progress: bool = True,
) -> pd.DataFrame:
    """Run every chunk of ``spec`` not already on disk; return (and write) the full table.

    ``scheduler="inline"`` runs the chunks one after the other in this process
    (no Dask), which tests and debugging like.
    """
    local = 1 if scheduler == "inline" else workers or (None if scheduler else os.cpu_count())
    est = check_feasible(spec, local)  # before anything is written
    if show_progress and est.seconds > 60:
        print(f"sweep: {est.text()} (a first guess: measured once chunks finish)", file=sys.stderr)
    _prepare(spec, out, resume, force)
    todo = [k for k in range(spec.n_chunks) if not chunk_path(out, k).is_file()]
    done_throws = spec.throws - sum(len(spec.chunk_range(k)) for k in todo)
    pace = Pace(spec.throws - done_throws, max(1, min(local or 1, len(todo))), show_progress)
    with progress("throws", spec.throws, enabled=show_progress) as bar:
        bar.advance(done_throws)
        if todo and scheduler == "inline":
            for k in todo:
                _store(out, k, chunk_fn(spec, k))
                bar.advance(len(spec.chunk_range(k)))
                pace.done(len(spec.chunk_range(k)))
        elif todo:
            from distributed import as_completed

            with dask_client(scheduler, workers) as client:
                futures = {
                    client.submit(
                        chunk_fn, spec, k, key=f"sweep-{spec.digest()}-{k}", pure=False, retries=2
                    ): k
                    for k in todo
                }
                for fut in as_completed(futures):
                    k = futures[fut]
                    _store(out, k, fut.result())
                    bar.advance(len(spec.chunk_range(k)))
                    pace.done(len(spec.chunk_range(k)))
    table = pd.concat(
        [pd.read_parquet(chunk_path(out, k)) for k in range(spec.n_chunks)], ignore_index=True
    )
    table = table.sort_values(["throw", "contender"], kind="stable").reset_index(drop=True)
    with atomic_path(out / "results.parquet") as tmp:
        table.to_parquet(tmp, index=False)
    return table
