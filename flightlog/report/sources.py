"""Where a report's runs come from: Trace files, or logs replayed through the controller.

``flightlog report`` reads a Trace file; ``flightlog replay --report`` uses the
replay's own Trace; ``flightlog compare A B`` accepts either for each side:
a Trace file (``.parquet``, or a ``.csv`` whose header has the Trace's
columns) is read as it is, anything else is opened as a log and replayed with
that side's parameters.  A log's ``truth`` stream (closed-loop simulations)
becomes the run's :class:`~flightlog.report.context.Trajectory`.
"""

from __future__ import annotations

from pathlib import Path

from controller import ControllerParams, Trace
from flightlog.importers import ImportOptions
from flightlog.report.context import Run, Trajectory
from flightlog.run.replay import ReplayResult, file_digest, replay
from flightlog.run.trace_io import read_trace

TRACE_MARKERS = ("gamma_a", "gamma_mu", "gamma_R")
"""Columns only a Trace has: a CSV with any of them is read as a Trace, not a log."""


def is_trace_file(path: Path) -> bool:
    """True when ``path`` is meant as a Trace file (Parquet, or CSV with Trace columns)."""
    suffix = path.suffix.lower()
    if suffix == ".parquet":
        return True
    if suffix != ".csv" or not path.is_file():
        return False
    with path.open("r", encoding="utf-8", errors="replace") as fh:
        header = {c.strip().strip('"') for c in fh.readline().split(",")}
    return any(m in header for m in TRACE_MARKERS)


def trace_file_run(path: Path, label: str | None = None) -> Run:
    """A run from a Trace file (raises LogFormatError for a file of the wrong shape)."""
    trace = read_trace(path)
    trace.metadata.setdefault("source", str(path))
    trace.metadata["trace_file"] = str(path)
    trace.metadata["trace_sha256"] = file_digest(path)
    return Run(label or _default_label(trace, path), trace)


def replay_run(result: ReplayResult, label: str | None = None) -> Run:
    """A run from a replay; its log's truth stream, when present, gives the trajectory."""
    trajectory = Trajectory.from_truth(result.log["truth"]) if "truth" in result.log else None
    trace = result.trace
    label = label or _default_label(trace, Path(result.log.metadata.source))
    return Run(label, trace, trajectory, tuple(result.log.events))


def load_run(
    path: Path,
    params: ControllerParams | None = None,
    options: ImportOptions | None = None,
    rate: float | None = None,
    label: str | None = None,
) -> Run:
    """A Trace file as it is, or a log replayed with ``params`` (see the module docstring)."""
    if is_trace_file(path):
        return trace_file_run(path, label)
    return replay_run(replay(path, params, options, rate=rate), label)


def _default_label(trace: Trace, path: Path) -> str:
    variant = trace.metadata.get("variant")
    return f"{path.stem} ({variant})" if variant else path.stem
