"""Open-loop replay: a recorded log drives the controller; the Trace says what it would do.

A simulated log knows the controller that flew it (:mod:`flightlog.log.provenance`):
the Trace's metadata keeps it as ``flown_by``, and replaying with other settings
adds one warning to the log ("flown by paper-errata-gated (parameters ...),
replayed with paper (parameters ...)").
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller import ControllerInputs, ControllerParams, DeploymentController, Trace
from flightlog.errors import naming_log
from flightlog.importers import ImportOptions, open_log
from flightlog.log import provenance
from flightlog.log.align import Alignment, controller_inputs
from flightlog.log.anomalies import explain_anomalies, log_anomalies
from flightlog.log.types import FlightLog
from flightlog.log.verdict import judge, on_ground_until
from flightlog.run.outcome import (
    OPEN_LOOP_OUTCOME,
    ground_from_altitude,
    ground_from_truth,
    run_outcome,
)


def file_digest(path: Path) -> str:
    """SHA-256 of a file, or of a directory's files in name order."""
    h = hashlib.sha256()
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    for f in files:
        with f.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


@dataclass
class ReplayResult:
    """What a replay produced: the Trace, the log it came from and how it was aligned."""

    trace: Trace
    log: FlightLog
    inputs: ControllerInputs
    alignment: Alignment
    comparison: dict[str, float] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: source, events, outcome, warnings, logged-output comparison."""
        t = self.trace.time
        return {
            "source": self.log.metadata.source,
            "format": self.log.metadata.format,
            "samples": len(self.trace),
            "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            "verdict": self.trace.metadata.get("verdict"),
            "events": self.trace.events.to_dict(),
            "outcome": run_outcome(self.trace),
            "outcome_of": OPEN_LOOP_OUTCOME,
            "variant": self.trace.metadata.get("variant"),
            "scaling": self.trace.metadata.get("scaling"),
            "warnings": list(self.log.metadata.warnings),
            "logged_output_max_abs_diff": dict(self.comparison),
        }


def compare_logged(trace: Trace, log: FlightLog) -> dict[str, float]:
    """Largest |computed - logged| per signal the log has its own record of.

    The logged controller stream is sampled onto the Trace's ticks causally.  Only a
    column named as a Trace signal is compared (same name, same quantity and unit):
    logged motor commands ``u_i`` (:data:`~flightlog.log.types.MOTOR_COMMANDS`, normalised)
    are not the Trace's ``f_i`` [N] or ``omega_i`` [rad/s] and are left out.
    """
    if "controller" not in log:
        return {}
    logged = log["controller"]
    out: dict[str, float] = {}
    t = trace.time
    tl = logged["t"].to_numpy()
    idx = np.searchsorted(tl, t, side="right") - 1
    ok = idx >= 0
    for name in logged.columns:
        if name == "t" or name not in trace.columns:
            continue
        vals = logged[name].to_numpy(dtype=np.float64)[idx[ok]]
        diff = np.abs(trace[name][ok] - vals)
        if np.isfinite(diff).any():
            out[name] = float(np.nanmax(diff))
    return out


def replay_log(
    log: FlightLog | str | Path,
    params: ControllerParams | None = None,
    rate: float | None = None,
    *,
    start: float | str | None = None,
    end: float | str | None = None,
) -> ReplayResult:
    """Replay a log: an opened :class:`FlightLog`, or the path of one (see :func:`replay`).

    ``start``/``end``: replay only that time window, as the CLI's ``--start``/``--end``
    (seconds from the first sample, Unix seconds, or ISO 8601); an opened log is cropped
    in a copy, never in place.
    """
    if isinstance(log, str | Path):
        return replay(log, params, rate=rate, start=start, end=end)
    if not isinstance(log, FlightLog):
        raise TypeError(
            f"replay_log takes a FlightLog or the path of a log (str or Path), "
            f"not {type(log).__name__}"
        )
    if start is not None or end is not None:
        import copy

        from flightlog.log.window import TimeWindow, crop_log

        window = TimeWindow.parse(
            None if start is None else str(start), None if end is None else str(end)
        )
        if window is not None:
            log = crop_log(copy.deepcopy(log), window)
    with naming_log(log.metadata.source, "cannot be replayed"):
        inputs, alignment = controller_inputs(log, rate=rate)
    ctl = DeploymentController(params)
    flown = log.metadata.extra.get(provenance.KEY)
    note = provenance.mismatch(flown, ctl.params)
    if note is not None:
        log.warn(note)
    with naming_log(log.metadata.source, "cannot be replayed"):
        trace = ctl.run(inputs)
    if flown:
        trace.metadata["flown_by"] = {k: v for k, v in flown.items() if k != "params"}
    trace.metadata.update(
        {
            "source": log.metadata.source,
            "format": log.metadata.format,
            "mode": "open-loop",
            "rate": rate,
            "conversions": list(log.metadata.conversions),
            "warnings": list(log.metadata.warnings),
            "topic_map": dict(log.metadata.topic_map),
            "start_ns": log.metadata.start_ns,
        }
    )
    verdict = judge(log)
    trace.metadata["verdict"] = verdict.to_dict()
    ground = ground_from_truth(log, trace.events.t_recovered)
    if ground is None and not verdict.is_throw:  # a flight's landing or crash, from its altitude
        ground = ground_from_altitude(log, on_ground_until(log))
    trace = trace.with_ground(ground)
    trace = trace.with_log_anomalies(log_anomalies(log))
    trace = explain_anomalies(trace, log, verdict)
    if "window" in log.metadata.extra:
        trace.metadata["window"] = dict(log.metadata.extra["window"])
    return ReplayResult(trace, log, inputs, alignment, compare_logged(trace, log))


def replay(
    path: str | Path,
    params: ControllerParams | None = None,
    options: ImportOptions | None = None,
    rate: float | None = None,
    *,
    start: float | str | None = None,
    end: float | str | None = None,
) -> ReplayResult:
    """Open any supported log and replay it open-loop through the controller.

    ``start``/``end``: the time window (see :func:`flightlog.open_log`).

    The file's SHA-256 is computed on a thread while the log is read (hashlib and
    file reads release the GIL): ~0.07 s of a 65 MB log off the replay's path.
    """
    p = Path(path)
    digest: dict[str, str | BaseException] = {}

    def hash_file() -> None:
        try:
            digest["sha256"] = file_digest(p)
        except BaseException as err:  # raised below, in the caller's thread
            digest["sha256"] = err

    hasher = threading.Thread(target=hash_file, name="flightlog-sha256")
    hasher.start()
    try:
        log = open_log(p, options, start=start, end=end)
    finally:
        hasher.join()  # no thread left running: later stages may fork
    sha = digest["sha256"]
    if isinstance(sha, BaseException):
        raise sha
    result = replay_log(log, params, rate)
    result.trace.metadata["source_sha256"] = sha
    return result
