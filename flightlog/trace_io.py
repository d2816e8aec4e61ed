"""Reading and writing Traces: CSV or Parquet, chosen by the file's extension.

CSV: a header with SPEC's column names, one row per tick, written with full
float64 precision (``%.17g``).  Parquet: the same columns; the Trace's events
and metadata go in the file's key-value metadata as JSON.  A CSV Trace keeps
its metadata in a ``<name>.json`` sidecar.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller import TRACE_COLUMNS, Trace
from flightlog.errors import LogFormatError
from flightlog.fileio import atomic_path

SUFFIXES = (".csv", ".parquet")


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + ".json")


def write_trace(trace: Trace, path: str | Path) -> Path:
    """Write ``trace`` to ``path`` (``.csv`` or ``.parquet``), atomically."""
    p = Path(path)
    df = trace.to_frame()
    meta = {"events": trace.events.to_dict(), "metadata": trace.metadata}
    suffix = p.suffix.lower()
    if suffix == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pandas(df, preserve_index=False)
        table = table.replace_schema_metadata(
            {**(table.schema.metadata or {}), b"flightlog": json.dumps(meta, default=str).encode()}
        )
        with atomic_path(p) as tmp:
            pq.write_table(table, tmp)
    elif suffix == ".csv":
        with atomic_path(p) as tmp:
            df.to_csv(tmp, index=False, float_format="%.17g")
        with atomic_path(_sidecar(p)) as tmp:
            tmp.write_text(json.dumps(meta, indent=1, default=str))
    else:
        raise LogFormatError(
            p, f"a Trace is written as .csv or .parquet, not {p.suffix or 'no extension'!r}"
        )
    return p


def read_trace(path: str | Path) -> Trace:
    """Read a Trace written by :func:`write_trace` (or any table with SPEC's columns)."""
    p = Path(path)
    if not p.is_file():
        raise LogFormatError(p, "no such Trace file")
    meta: dict[str, Any] = {}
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
    return Trace.from_array(np.ascontiguousarray(data), meta.get("metadata", {}))
