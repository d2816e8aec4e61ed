"""Trace files: the Parquet written a row group at a time is the table of the whole Trace."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from controller import Trace
from flightlog.log.synthetic import synthetic_throw
from flightlog.run.replay import replay
from flightlog.run.trace_io import _write_parquet, read_trace, trace_units, write_trace

IMU = ["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An IMU-only canonical CSV (the replay estimates the attitude, as for issue 27's log)."""
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=250.0, noise=0.05)[IMU].to_csv(path, index=False)
    return path


def _meta(trace: Trace) -> dict[str, object]:
    units = trace_units(list(trace.columns))
    return {"events": trace.events.to_dict(), "metadata": trace.metadata, "units": units}


def _whole_table(trace: Trace) -> pa.Table:
    """The Trace as one table made at once (how write_trace wrote it before issue 27)."""
    df = trace.to_frame()
    units = trace_units(list(df.columns))
    table = pa.Table.from_pandas(df, preserve_index=False)
    fields = [f.with_metadata({b"unit": units[f.name].encode()}) for f in table.schema]
    table = table.cast(pa.schema(fields, metadata=table.schema.metadata))
    meta = json.dumps(_meta(trace), default=str).encode()
    return table.replace_schema_metadata({**(table.schema.metadata or {}), b"flightlog": meta})


@pytest.mark.parametrize("rows", [1, 7, 1000, 1 << 20])
def test_parquet_written_in_blocks_is_the_whole_table(tmp_path: Path, log: Path, rows: int) -> None:
    fresh = replay(log).trace  # its derived columns not made yet: each block makes its own
    assert "q_r_w" not in fresh.store._arrays
    path = tmp_path / "t.parquet"
    _write_parquet(fresh, path, _meta(fresh), rows)
    assert "q_r_w" not in fresh.store._arrays  # never made whole
    got, want = pq.read_table(path), _whole_table(replay(log).trace)
    assert got.schema.equals(want.schema, check_metadata=True)
    assert got.equals(want)
    assert pq.ParquetFile(path).num_row_groups == -(-len(fresh) // rows)


def test_write_trace_parquet_is_the_whole_table_and_reads_back(tmp_path: Path, log: Path) -> None:
    trace = replay(log).trace
    got = pq.read_table(write_trace(trace, tmp_path / "t.parquet"))
    want = _whole_table(trace)
    assert got.schema.equals(want.schema, check_metadata=True) and got.equals(want)
    assert np.isnan(trace["z"]).all() and got.column("z").null_count == len(trace)  # NaN: null
    meta = pq.ParquetFile(tmp_path / "t.parquet").metadata  # no dictionary pages (issue 27)
    for g in range(meta.num_row_groups):
        for k in range(meta.num_columns):
            encodings = meta.row_group(g).column(k).encodings
            assert not any("DICTIONARY" in e for e in encodings), (k, encodings)
    back = read_trace(tmp_path / "t.parquet")
    assert back.events.to_dict() == trace.events.to_dict()
    for c in trace.columns:
        np.testing.assert_array_equal(back[c], trace[c], err_msg=c)
