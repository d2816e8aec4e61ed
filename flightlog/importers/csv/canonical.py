"""Canonical CSV (SPEC section 4): one wide table, header row, ``t`` first.

Required: ``t, acc_x, acc_y, acc_z, gyro_x, gyro_y, gyro_z``; optional:
``q_w, q_x, q_y, q_z, z, z_dot, q_usr_w, q_usr_x, q_usr_y, q_usr_z, z_usr``
and any Trace column or normalised motor command ``u_1..u_12`` (kept as the
``controller`` stream, :data:`~flightlog.log.types.MOTOR_COMMANDS`).  Units are SI; rows
whose required values are NaN are dropped with a warning; duplicate,
decreasing or infinite timestamps are an error naming the row.  A PlotJuggler-style wide CSV
(``__time`` or ``time``, then ``/topic/field`` columns) is recognised by its
header and read by :mod:`flightlog.importers.csv.plotjuggler` without a map.  A sidecar
``NAME.csv.json``
written by flightlog's CSV writer gives a simulated log's provenance
(:mod:`flightlog.log.provenance`).

What real files add, and what is done about it:

* integer nanosecond times (``t`` from a ROS stamp or ``time.time_ns()``) are
  recognised by their steps (integers, a median step of 10 us to 1 s when read as
  nanoseconds, which as seconds would be hours) and converted, with a warning; the
  absolute start goes to the metadata;
* a column nothing reads (a ``frame_id``, a text label, a misspelt name) is
  ignored, named in one warning; a text value in a column that is read is an
  error naming the column, row and value;
* an incomplete quaternion (``q_w``, ``q_x``, ``q_z`` without ``q_y``) or a column
  name given twice is an error naming the columns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from controller.layout import TRACE_COLUMNS
from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions
from flightlog.importers.csv import read_csv
from flightlog.importers.limits import NS_MAX
from flightlog.log import provenance
from flightlog.log.types import OPTIONAL_COLUMNS, STREAM_COLUMNS, FlightLog, LogMetadata

REQUIRED = ("t", *STREAM_COLUMNS["imu"])
GROUPS = {
    "attitude": ("q_w", "q_x", "q_y", "q_z"),
    "altitude": ("z", "z_dot"),
    "pilot": ("q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"),
}


LOGGED = {*TRACE_COLUMNS, *OPTIONAL_COLUMNS["controller"]}
"""Columns kept as the ``controller`` stream: the Trace's and the motor commands."""
QUATERNIONS = (GROUPS["attitude"], GROUPS["pilot"][:4])
NS_STEPS = (1e4, 1e9)
"""Median step of integer times [ns] recognised as nanoseconds (100 kHz to 1 Hz)."""


def check_time(path: Path, t: np.ndarray, what: str = "t", rows: np.ndarray | None = None) -> None:
    """Raise naming the first row where ``t`` is not finite or does not strictly increase
    (1 = first data row).

    ``rows`` gives each sample's 0-based data row in the file when some rows were dropped.
    """

    def row(i: int) -> int:
        return int(rows[i]) + 1 if rows is not None else i + 1

    inf = np.flatnonzero(~np.isfinite(t))
    if len(inf):
        i = int(inf[0])
        raise LogFormatError(
            path, f"time {float(t[i])} in column {what!r} at data row {row(i)} is not finite"
        )
    if len(t) and float(np.abs(t).max()) * 1e9 > NS_MAX:
        i = int(np.abs(t).argmax())
        raise LogFormatError(
            path,
            f"time {float(t[i]):.6g} s in column {what!r} at data row {row(i)} is past the "
            "int64 nanosecond range (year 2262); t is in seconds",
        )
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if len(bad):
        i = int(bad[0]) + 1
        kind = "duplicate" if steps[bad[0]] == 0 else "decreasing"
        raise LogFormatError(
            path, f"{kind} timestamp in column {what!r} at data row {row(i)} ({float(t[i])!r})"
        )


def frame_to_log(path: Path, df: pd.DataFrame, fmt: str = "csv") -> FlightLog:
    """Split a canonical wide table into streams (shared by the CSV importer and writers' tests)."""
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise LogFormatError(
            path,
            f"missing required column(s) {', '.join(missing)} of the canonical CSV; for another "
            "layout give a column/unit map with --mapping MAP.toml "
            "(e.g. sample_logs/maps/ansfl.toml; see flightlog.importers.csv.mapping)",
        )
    for quat in QUATERNIONS:
        have = [c for c in quat if c in df.columns]
        if have and len(have) < len(quat):
            gone = ", ".join(c for c in quat if c not in have)
            raise LogFormatError(
                path, f"incomplete quaternion: column(s) {gone} missing beside {', '.join(have)}"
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
    trace_cols = [c for c in df.columns if c in LOGGED and c not in df.columns[:0]]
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
            from flightlog.importers.csv.mapping import read_mapped_csv

            return read_mapped_csv(path, options)
        from flightlog.importers.csv.plotjuggler import is_plotjuggler, read_plotjuggler

        with path.open("r", encoding="utf-8", errors="replace") as fh:
            header = fh.readline().rstrip("\r\n").split(",")
        if is_plotjuggler(header):
            return read_plotjuggler(path, options)
        try:
            df = read_csv(path)
        except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
            raise LogFormatError(path, f"not a readable CSV: {err}") from err
        _unique_header(path)
        df, notes = _numeric(path, df)
        df, start_ns, time_note = _seconds(df)
        log = frame_to_log(path, df)
        log.metadata.start_ns += start_ns
        if time_note:
            log.metadata.conversions.append(time_note)
            log.warn(time_note)
        for note in notes:
            log.warn(note)
        prov, problem = provenance.read_sidecar(path)
        if prov is not None:
            log.metadata.extra[provenance.KEY] = prov
        if problem is not None:
            log.warn(problem)
        return log


def _used(column: str) -> bool:
    """Whether the canonical reader takes ``column``."""
    return column in REQUIRED or column in LOGGED or any(column in g for g in GROUPS.values())


def _unique_header(path: Path) -> None:
    """A column name given twice is an error (pandas would rename the second ``t.1``)."""
    with path.open(encoding="utf-8", errors="replace") as fh:
        names = [n.strip() for n in fh.readline().split(",")]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise LogFormatError(path, f"column(s) {', '.join(map(repr, twice))} appear twice")


def _numeric(path: Path, df: pd.DataFrame) -> tuple[pd.DataFrame, list[str]]:
    """Numbers in every column read; the others dropped and named in one note."""
    unused = [str(c) for c in df.columns if not _used(str(c))]
    out = df.drop(columns=unused)
    for c in out.columns:
        if pd.api.types.is_numeric_dtype(out[c]):
            continue
        num = pd.to_numeric(out[c], errors="coerce")
        bad = np.flatnonzero(num.isna().to_numpy() & out[c].notna().to_numpy())
        if len(bad):  # what pandas gave up on, read as Python reads a number ("1e400": inf)
            values = num.to_numpy(dtype=np.float64).copy()
            for i in bad:
                try:
                    values[i] = float(str(out[c].iloc[i]))
                except ValueError:
                    raise LogFormatError(
                        path,
                        f"column {c!r} at data row {i + 1} holds {str(out[c].iloc[i])[:40]!r}, "
                        "not a number",
                    ) from None
            num = pd.Series(values, index=out.index)
        out[c] = num
    notes = []
    if unused:
        kinds = [f"{c} (text)" if not pd.api.types.is_numeric_dtype(df[c]) else c for c in unused]
        notes.append(f"column(s) not used by the canonical CSV reader, ignored: {', '.join(kinds)}")
    return out, notes


def _seconds(df: pd.DataFrame) -> tuple[pd.DataFrame, int, str]:
    """Integer nanosecond times as seconds from the first row: (frame, start [ns], note)."""
    if "t" not in df.columns:
        return df, 0, ""  # frame_to_log names the missing columns
    col = df["t"]
    if pd.api.types.is_integer_dtype(col):
        ns = col.to_numpy(dtype=np.int64)
        first = int(ns[0]) if len(ns) else 0
        rel = (ns - first).astype(np.float64)
    else:
        vals = col.to_numpy(dtype=np.float64)
        ok = vals[np.isfinite(vals)]
        if len(ok) < 2 or np.any(np.mod(ok, 1) != 0) or np.abs(ok).max() > NS_MAX:
            return df, 0, ""
        first = int(ok[0])
        rel = vals - float(first)  # NaN rows stay NaN (and are dropped with a warning)
    steps = np.diff(rel[np.isfinite(rel)])
    med = float(np.median(steps)) if len(steps) else 0.0
    if not NS_STEPS[0] <= med <= NS_STEPS[1]:
        return df, 0, ""
    out = df.copy()
    out["t"] = rel * 1e-9
    note = (
        f"t holds integer nanoseconds (median step {med:.0f} ns, {1e9 / med:.4g} Hz): "
        f"converted to seconds from the first row (start {first} ns)"
    )
    return out, first, note


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


IMPORTER = CsvImporter()
