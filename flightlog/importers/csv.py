"""Canonical CSV (SPEC section 4): one wide table, header row, ``t`` first.

Required: ``t, acc_x, acc_y, acc_z, gyro_x, gyro_y, gyro_z``; optional:
``q_w, q_x, q_y, q_z, z, z_dot, q_usr_w, q_usr_x, q_usr_y, q_usr_z, z_usr``
and any Trace column or normalised motor command ``u_1..u_12`` (kept as the
``controller`` stream, :data:`~flightlog.types.MOTOR_COMMANDS`).  Units are SI; rows
whose required values are NaN are dropped with a warning; duplicate or
decreasing timestamps are an error naming the row.  A PlotJuggler-style wide CSV
(``__time`` or ``time``, then ``/topic/field`` columns) is recognised by its
header and read by :mod:`.plotjuggler` without a map.  A sidecar ``NAME.csv.json``
written by flightlog's CSV writer gives a simulated log's provenance
(:mod:`flightlog.provenance`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from controller.layout import TRACE_COLUMNS
from flightlog import provenance
from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions
from flightlog.types import OPTIONAL_COLUMNS, STREAM_COLUMNS, FlightLog, LogMetadata

REQUIRED = ("t", *STREAM_COLUMNS["imu"])
GROUPS = {
    "attitude": ("q_w", "q_x", "q_y", "q_z"),
    "altitude": ("z", "z_dot"),
    "pilot": ("q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"),
}


def check_time(path: Path, t: np.ndarray, what: str = "t", rows: np.ndarray | None = None) -> None:
    """Raise naming the first row where ``t`` does not strictly increase (1 = first data row).

    ``rows`` gives each sample's 0-based data row in the file when some rows were dropped.
    """
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if len(bad):
        i = int(bad[0]) + 1
        kind = "duplicate" if steps[bad[0]] == 0 else "decreasing"
        row = int(rows[i]) + 1 if rows is not None else i + 1
        raise LogFormatError(
            path, f"{kind} timestamp in column {what!r} at data row {row} ({float(t[i])!r})"
        )


def frame_to_log(path: Path, df: pd.DataFrame, fmt: str = "csv") -> FlightLog:
    """Split a canonical wide table into streams (shared by the CSV importer and writers' tests)."""
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise LogFormatError(
            path,
            f"missing required column(s) {', '.join(missing)} of the canonical CSV; for another "
            "layout give a column/unit map with --mapping MAP.toml "
            "(e.g. sample_logs/maps/ansfl.toml; see flightlog.importers.csv_mapping)",
        )
    log = FlightLog(metadata=LogMetadata(source=str(path), format=fmt, time_source="log"))
    bad = df[list(REQUIRED)].isna().any(axis=1).to_numpy()
    if len(bad) == 0:
        raise LogFormatError(path, "no data rows (header only)")
    if bad.all():
        raise LogFormatError(path, "every row has a NaN in a required column")
    if bad.any():
        rows = np.flatnonzero(bad)
        log.warn(
            f"{len(rows)} row(s) with NaN in required columns dropped "
            f"(first at data row {int(rows[0]) + 1})"
        )
        df = df[~bad].reset_index(drop=True)
    kept = np.flatnonzero(~bad)  # file data rows of what is left, for error messages
    t = df["t"].to_numpy(dtype=np.float64)
    check_time(path, t, rows=kept)
    log.streams["imu"] = df[list(REQUIRED)].astype(np.float64).reset_index(drop=True)
    log.metadata.topic_map["imu"] = "columns acc_*, gyro_*"
    for role, cols in GROUPS.items():
        present = [c for c in cols if c in df.columns]
        if not present:
            continue
        sub = df[["t", *present]].dropna(subset=present, how="all").astype(np.float64)
        if len(sub):
            log.streams[role] = sub.reset_index(drop=True)
            log.metadata.topic_map[role] = f"columns {', '.join(present)}"
    logged = {*TRACE_COLUMNS, *OPTIONAL_COLUMNS["controller"]}
    trace_cols = [c for c in df.columns if c in logged and c not in df.columns[:0]]
    ctl = [c for c in trace_cols if c not in REQUIRED and all(c not in g for g in GROUPS.values())]
    ctl = [c for c in ctl if c not in ("z", "z_dot")]
    if ctl:
        log.streams["controller"] = df[["t", *ctl]].astype(np.float64).reset_index(drop=True)
        log.metadata.topic_map["controller"] = f"{len(ctl)} logged controller columns"
    log.rebase_time()
    return log


class CsvImporter:
    """Canonical CSV; a TOML column/unit map (``ImportOptions.mapping``) for anything else."""

    name = "csv"

    def sniff(self, path: Path) -> bool:
        """A regular file whose first line is a comma-separated header of names."""
        if not path.is_file():
            return False
        with path.open("rb") as fh:
            head = fh.read(4096)
        if b"\x00" in head:
            return False
        try:
            first = head.decode("utf-8").splitlines()[0]
        except (UnicodeDecodeError, IndexError):
            return False
        fields = [f.strip() for f in first.split(",")]
        return len(fields) >= 2 and all(f and not _is_number(f) for f in fields)

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read a canonical CSV, or a mapped one when ``options.mapping`` is given."""
        if options.mapping is not None:
            from flightlog.importers.csv_mapping import read_mapped_csv

            return read_mapped_csv(path, options)
        from flightlog.importers.plotjuggler import is_plotjuggler, read_plotjuggler

        with path.open("r", encoding="utf-8", errors="replace") as fh:
            header = fh.readline().rstrip("\r\n").split(",")
        if is_plotjuggler(header):
            return read_plotjuggler(path, options)
        try:
            df = pd.read_csv(path)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
            raise LogFormatError(path, f"not a readable CSV: {err}") from err
        try:
            df = df.apply(pd.to_numeric)
        except (ValueError, TypeError) as err:
            raise LogFormatError(path, f"non-numeric value: {err}") from err
        log = frame_to_log(path, df)
        prov, problem = provenance.read_sidecar(path)
        if prov is not None:
            log.metadata.extra[provenance.KEY] = prov
        if problem is not None:
            log.warn(problem)
        return log


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


IMPORTER = CsvImporter()
