"""Batch replay: every log of a directory (or a glob) through the controller, one summary table.

A team's day of recorded throws replays in one command, on this machine's cores
or on a Dask cluster (:mod:`flightlog.sweep.backend`); a log that cannot be
read is a row with its error, not a failed batch.
"""

from __future__ import annotations

import glob as globlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from controller import ControllerParams
from flightlog.errors import FlightlogError
from flightlog.importers import ImportOptions, detect_format
from flightlog.progress import progress
from flightlog.run.outcome import OUTCOME_FIELDS, run_outcome

NOT_LOGS = (".json", ".md", ".toml", ".parquet", ".py", ".yaml", ".txt", ".html", ".png", ".svg")
"""Names never tried as logs (side files: sidecars, maps, goldens, reports)."""


@dataclass(frozen=True)
class LogScan:
    """What a directory or glob holds: the logs, and the files that are not logs."""

    logs: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)


def is_glob(target: str | Path) -> bool:
    """True when ``target`` is a glob pattern rather than a path."""
    return any(c in str(target) for c in "*?[")


def _in_bag(path: Path) -> bool:
    """True when ``path`` lies inside a ROS 2 bag directory (one with a metadata.yaml)."""
    return any((parent / "metadata.yaml").is_file() for parent in path.parents)


def scan_logs(target: str | Path) -> LogScan:
    """Logs named by a directory (searched recursively) or a glob pattern.

    A ROS 2 bag directory counts as one log: neither the directory walk nor
    a glob (``logs/**/*.mcap``) lists the files inside it.  Hidden names are
    ignored; side files (:data:`NOT_LOGS`) and unrecognised files are skipped.
    """
    if is_glob(target):
        candidates = [Path(p) for p in sorted(globlib.glob(str(target), recursive=True))]
        candidates = [p for p in candidates if not _in_bag(p)]
    else:
        root = Path(target)
        hidden = (p for p in root.rglob("*") if any(n[0] == "." for n in p.relative_to(root).parts))
        candidates = sorted(set(root.rglob("*")) - set(hidden))
    scan = LogScan()
    for path in candidates:
        if any(parent in scan.logs for parent in path.parents):
            continue  # inside a bag directory already listed
        if path.is_dir() and not (path / "metadata.yaml").is_file():
            continue  # a plain folder: its files are candidates themselves
        if path.name.lower().endswith(NOT_LOGS):
            scan.skipped.append(path)
            continue
        try:
            detect_format(path)
        except FlightlogError:
            scan.skipped.append(path)
            continue
        scan.logs.append(path)
    return scan


def find_logs(target: str | Path) -> list[Path]:
    """The logs of :func:`scan_logs`."""
    return scan_logs(target).logs


def summarise(
    path: Path,
    params: ControllerParams | None,
    label: str | None = None,
    options: ImportOptions | None = None,
    report: Path | None = None,
) -> dict[str, Any]:
    """Replay one log and summarise it as one table row (any failure becomes a row too).

    ``options`` (topics, time source, mapping) apply to the import; ``report``:
    also write the log's report into that directory
    (:func:`flightlog.batch.index.log_report`).
    """
    from flightlog.run.replay import replay

    row: dict[str, Any] = {"log": label or str(path)}
    try:
        result = replay(path, params, options)
    except FlightlogError as err:
        row["error"] = str(err)
        return row
    except OSError as err:
        row["error"] = f"{err.filename or path}: {err.strerror or err}"
        return row
    except Exception as err:  # a damaged log must not end the batch: the row says what
        row["error"] = f"{path}: {type(err).__name__}: {err}"
        return row
    ev = result.trace.events
    t = result.trace.time
    out = run_outcome(result.trace)
    t_rec = out["t_recovered"]  # None for a log that is not a throw (flightlog.log.verdict)
    row.update(
        {
            "verdict": out["verdict"],
            "format": result.log.metadata.format,
            "ticks": len(t),
            "duration_s": float(t[-1] - t[0]),
            "t_launch": ev.t_launch,
            "launches": len(ev.launches),
            "free_falls": len(ev.free_falls),
            "first_free_fall_s": (ev.free_falls[0][1] - ev.free_falls[0][0])
            if ev.free_falls
            else None,
            "t_recovered": t_rec,
            "recovery_after_launch_s": (
                t_rec - ev.t_launch if t_rec is not None and ev.t_launch is not None else None
            ),
            **{k: v for k, v in out.items() if k in BATCH_OUTCOME},
            "anomalies": len(ev.anomalies),
            "anomaly_text": " | ".join(f"{a.t:.3f} s {a.kind}" for a in ev.anomalies),
            "warnings": len(result.log.metadata.warnings),
            "warning_text": " | ".join(result.log.metadata.warnings),
            "error": None,
        }
    )
    if report is not None:
        from flightlog.batch.index import log_report

        try:
            row.update(log_report(result, report))
        except FlightlogError as err:
            row["error"] = f"report not written: {err}"
    return row


BATCH_OUTCOME = ("category", *OUTCOME_FIELDS, "ground_source")
"""Outcome columns of a batch row (:func:`flightlog.run.outcome.run_outcome`; None: not known)."""


def replay_many(
    logs: list[Path],
    params: ControllerParams | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    show_progress: bool = True,
    options: ImportOptions | None = None,
    report: Path | None = None,
) -> pd.DataFrame:
    """Replay ``logs`` on the chosen backend (``"inline"``: in this process, in order).

    ``options`` (topics, time source, mapping) apply to every log; ``report``: a
    directory that gets each log's report (see
    :func:`flightlog.batch.index.report_dirs`).
    """
    from flightlog.batch.index import report_dirs

    dirs = report_dirs(logs, report) if report is not None else {}
    rows: list[dict[str, Any]] = []
    with progress("logs", len(logs), enabled=show_progress) as bar:
        if scheduler == "inline" or len(logs) <= 1:
            for path in logs:
                rows.append(summarise(path, params, None, options, dirs.get(path)))
                bar.advance()
        else:
            from distributed import as_completed

            from flightlog.sweep.backend import dask_client

            with dask_client(scheduler, workers) as client:
                futures = [
                    client.submit(
                        summarise, p.resolve(), params, str(p), options, dirs.get(p), pure=False
                    )
                    for p in logs
                ]
                for fut in as_completed(futures):
                    rows.append(fut.result())
                    bar.advance()
    order = {str(p): i for i, p in enumerate(logs)}
    rows.sort(key=lambda r: order[r["log"]])
    return integer_columns(pd.DataFrame(rows))


COUNTS = ("ticks", "launches", "free_falls", "resets", "anomalies", "warnings")
"""Batch columns that are counts: integers (a missing count, an unreadable log's, stays empty)."""


def integer_columns(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with its count columns as integers (pandas' nullable ``Int64``)."""
    for c in COUNTS:
        if c in table:
            table[c] = table[c].astype("Int64")
    return table


def replay_with_index(
    target: Path,
    logs: list[Path],
    out: Path,
    force: bool,
    params: Any,
    scheduler: str | None,
    workers: int | None,
    show_progress: bool,
    options: ImportOptions | None = None,
) -> pd.DataFrame:
    """Replay ``logs`` with a report each and the index, all into ``out`` (atomically).

    Nothing is left in ``out`` unless everything was written; ``force``
    replaces an existing folder that flightlog wrote (:func:`flightlog.fileio.atomic_dir`).
    ``options`` (topics, time source, mapping) apply to every log.
    """
    from flightlog.batch.index import write_batch_index
    from flightlog.fileio import atomic_dir

    with atomic_dir(out, force) as tmp:
        table = replay_many(logs, params, scheduler, workers, show_progress, options, report=tmp)
        write_batch_index(table, tmp, f"flightlog batch: {target}")
    return table
