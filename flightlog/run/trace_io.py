"""Reading and writing Traces: CSV, Parquet or MCAP, chosen by the file's extension.

MCAP (for Foxglove/Lichtblick and PlotJuggler, beside the log's own topics) is
:mod:`flightlog.run.trace_mcap`.

CSV: a header with SPEC's column names, one row per tick, written with full
float64 precision (``%.17g``).  Parquet: the same columns; the Trace's events
and metadata go in the file's key-value metadata as JSON.  A CSV Trace keeps
its metadata in a ``<name>.json`` sidecar.

Every column carries its unit (:data:`controller.layout.COLUMN_UNITS`, the one
table): in the ``units`` entry of that JSON, and in Parquet also as each
field's own ``unit`` metadata.  Reading checks them: a column in degrees (or
deg/s) where the table says rad (rad/s) is converted, with a warning; any other
mismatch is an error naming the column.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller import COLUMN_UNITS, TRACE_COLUMNS, Trace
from flightlog.errors import FlightlogWarning, LogFormatError
from flightlog.fileio import atomic_path
from flightlog.log.anomalies import reworded
from flightlog.log.types import FlightLog

SUFFIXES = (".csv", ".parquet", ".mcap")
PARQUET_ROWS = 1 << 17
"""Rows per Parquet row group: a Trace is written a block of rows at a time (~47 MB of
its 45 float64 columns), never whole (issue 27: 10 M rows were 9.8 GB)."""
CONVERTIBLE = {("deg", "rad"): math.pi / 180.0, ("deg/s", "rad/s"): math.pi / 180.0}
"""(unit in a file, unit of the table) -> factor applied on reading."""


def trace_units(columns: list[str]) -> dict[str, str]:
    """The unit of each column (``""`` for a column the table does not know)."""
    return {c: COLUMN_UNITS.get(c, "") for c in columns}


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".json")


def write_trace(trace: Trace, path: str | Path, log: FlightLog | None = None) -> Path:
    """Write ``trace`` to ``path`` (``.csv``, ``.parquet`` or ``.mcap``), atomically.

    ``log``: for ``.mcap``, the log the Trace was replayed from, whose topics go in beside
    it (:func:`flightlog.run.trace_mcap.write_trace_mcap`); ignored by the other formats.
    """
    p = Path(path)
    if p.suffix.lower() == ".mcap":
        from flightlog.run.trace_mcap import write_trace_mcap

        return write_trace_mcap(trace, p, log)
    units = trace_units(list(trace.columns))
    meta = {"events": trace.events.to_dict(), "metadata": trace.metadata, "units": units}
    suffix = p.suffix.lower()
    if suffix == ".parquet":
        with atomic_path(p) as tmp:
            _write_parquet(trace, tmp, meta, PARQUET_ROWS)
    elif suffix == ".csv":
        with atomic_path(p) as tmp:
            trace.to_frame().to_csv(tmp, index=False, float_format="%.17g")
        with atomic_path(_sidecar(p)) as tmp:
            tmp.write_text(json.dumps(meta, indent=1, default=str))
    else:
        raise LogFormatError(
            p, f"a Trace is written as .csv, .parquet or .mcap, not {p.suffix or 'no extension'!r}"
        )
    return p


def _write_parquet(trace: Trace, path: Path, meta: dict[str, Any], rows: int) -> None:
    """The Trace as Parquet, ``rows`` rows (one row group) at a time.

    Each block is :meth:`Trace.to_frame` of those rows alone (derived columns computed
    for the block, :meth:`controller.trace.TraceColumns.rows`), so the whole Trace never
    lives as one table; the file reads back as the table of the whole Trace would be.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    # The schema of the table pandas would give (its b"pandas" metadata included, so the
    # file reads back as before), taken from one row; the blocks are then made from the
    # columns' arrays straight away: through a DataFrame each block was stacked into one
    # 2-D block and copied again (1.2 s a million rows, as long as deriving its columns).
    head = pa.Table.from_pandas(Trace(trace.store.rows(0, 1)).to_frame(), preserve_index=False)
    units = meta["units"]
    fields = [f.with_metadata({b"unit": units[f.name].encode()}) for f in head.schema]
    flightlog = json.dumps(meta, default=str).encode()
    schema = pa.schema(fields, metadata={**(head.schema.metadata or {}), b"flightlog": flightlog})
    # No dictionary encoding: every Trace column is float64 of many values, for which
    # pyarrow builds a dictionary page per column and chunk only to give it up; that was
    # 19 of the 24 s writing a 10 M-row Trace, whose file is 15 % smaller without it
    # (2.21 GB, not 2.61: benchmarks/bench_memory.py).  The values read back the same.
    with pq.ParquetWriter(path, schema, use_dictionary=False) as writer:
        for start in range(0, max(len(trace), 1), rows):  # an empty Trace: one empty block
            block = Trace(trace.store.rows(start, start + rows))
            # from_pandas: NaN becomes null, as pandas gave it
            columns = [pa.array(block[f.name], type=f.type, from_pandas=True) for f in schema]
            writer.write_table(pa.Table.from_arrays(columns, schema=schema))


def read_trace(path: str | Path) -> Trace:
    """Read a Trace written by :func:`write_trace` (or any table with SPEC's columns)."""
    p = Path(path)
    if not p.is_file():
        raise LogFormatError(p, "no such Trace file")
    if p.suffix.lower() == ".mcap":
        from flightlog.run.trace_mcap import read_trace_mcap

        return read_trace_mcap(p)
    meta: dict[str, Any] = {}
    table: Any = None
    try:
        if p.suffix.lower() == ".parquet":
            import pyarrow.parquet as pq

            table = pq.read_table(p)
            raw = (table.schema.metadata or {}).get(b"flightlog")
            meta = json.loads(raw) if raw else {}
            df = table.to_pandas()
        else:
            df = pd.read_csv(p)
            if _sidecar(p).is_file():
                meta = json.loads(_sidecar(p).read_text())
    except Exception as err:  # third-party parsers raise many types
        raise LogFormatError(p, f"not a readable Trace: {err}") from err
    df = _check_units(p, df, _declared_units(meta, table))
    missing = [c for c in TRACE_COLUMNS if c not in df.columns]
    if missing:
        shown = ", ".join(missing[:5]) + (
            f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        )
        raise LogFormatError(p, f"not a Trace: missing column(s) {shown}")
    try:
        data = df[list(TRACE_COLUMNS)].to_numpy(dtype=np.float64)
    except (ValueError, TypeError) as err:
        raise LogFormatError(p, f"not a Trace: non-numeric values ({err})") from err
    if len(data) == 0:
        raise LogFormatError(p, "not a Trace: no rows")
    return reworded(Trace.from_array(np.ascontiguousarray(data), meta.get("metadata", {})))


def _declared_units(meta: dict[str, Any], table: Any) -> dict[str, str]:
    """Units a file declares: the JSON's ``units``, then Parquet fields' own ``unit``."""
    out = {str(k): str(v) for k, v in (meta.get("units") or {}).items()}
    if table is not None:
        for f in table.schema:
            unit = (f.metadata or {}).get(b"unit")
            if unit is not None:
                out[f.name] = unit.decode()
    return out


def _check_units(path: Path, df: pd.DataFrame, declared: dict[str, str]) -> pd.DataFrame:
    """Columns in the table's units: known conversions applied (warned), others refused."""
    converted = []
    for col, unit in declared.items():
        want = COLUMN_UNITS.get(col)
        if want is None or col not in df.columns or unit in ("", want):
            continue
        factor = CONVERTIBLE.get((unit, want))
        if factor is None:
            raise LogFormatError(
                path, f"column {col!r} is in {unit!r}, but a Trace has it in {want!r}"
            )
        df[col] = pd.to_numeric(df[col], errors="coerce") * factor
        converted.append(f"{col} {unit} -> {want}")
    if converted:
        warnings.warn(f"{path}: converted {', '.join(converted)}", FlightlogWarning, stacklevel=3)
    return df
