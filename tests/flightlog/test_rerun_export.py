"""Rerun export: read the .rrd back with rerun's own reader and check entities and counts."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun.chunk as rerun_chunk

from controller import Trace
from flightlog.log.synthetic import synthetic_throw
from flightlog.report import Trajectory
from flightlog.report.rerun_export import SERIES, export_rerun
from flightlog.run.replay import replay


@pytest.fixture(scope="module")
def trace(tmp_path_factory: pytest.TempPathFactory) -> Trace:
    path = tmp_path_factory.mktemp("log") / "throw.csv"
    synthetic_throw(rate=500.0, t_hover=1.0).to_csv(path, index=False)
    return replay(path).trace


def _read(path: Path) -> tuple[dict[str, int], dict[str, list[Any]]]:
    """Rows per temporal entity, and the chunks (record batches) per entity."""
    rows: dict[str, int] = defaultdict(int)
    batches: dict[str, list[Any]] = defaultdict(list)
    for chunk in rerun_chunk.RrdReader(path).store().stream():
        batches[chunk.entity_path].append(chunk.to_record_batch())
        if not chunk.is_static:
            rows[chunk.entity_path] += chunk.num_rows
    return dict(rows), dict(batches)


def _column(batches: list[Any], name: str) -> list[Any]:
    out: list[Any] = []
    for rb in batches:
        if name in rb.schema.names:
            out += rb.column(rb.schema.names.index(name)).to_pylist()
    return out


def test_entities_and_sample_counts(tmp_path: Path, trace: Trace) -> None:
    out = export_rerun(trace, tmp_path / "run.rrd")
    assert out.is_file() and [p.name for p in tmp_path.iterdir()] == ["run.rrd"]
    rows, batches = _read(out)
    n = len(trace)
    expected = {"/world/vehicle"} | {f"/signals/{g}" for g in SERIES if g != "altitude"}
    for entity in expected:
        assert rows.get(entity) == n, entity
    assert "/signals/altitude" not in batches  # the log has no altitude
    assert {"/world", "/world/vehicle/body", "/world/vehicle/axes"} <= set(batches)
    assert "Boxes3D:half_sizes" in batches["/world/vehicle/body"][0].schema.names
    ev = trace.events
    assert rows["/events"] == len(ev.launches) + len(ev.free_falls) + len(ev.recoveries)


def test_values_and_timeline_round_trip(tmp_path: Path, trace: Trace) -> None:
    _, batches = _read(export_rerun(trace, tmp_path / "run.rrd"))
    switches = _column(batches["/signals/switches"], "Scalars:scalars")
    row = len(trace) // 2
    names = SERIES["switches"][0]
    assert switches[row] == pytest.approx([trace[c][row] for c in names])
    times = _column(batches["/signals/switches"], "time")
    assert times[row].total_seconds() == pytest.approx(trace.time[row], abs=1e-6)
    quats = _column(batches["/world/vehicle"], "Transform3D:quaternion")
    q = trace.quaternion("q")[row]
    assert np.asarray(quats[row][0]) == pytest.approx([q[1], q[2], q[3], q[0]], abs=1e-6)  # xyzw
    texts = _column(batches["/events"], "TextLog:text")
    assert any(t[0].startswith("a: tossing detected") for t in texts)  # one text per row


def test_position_from_a_trajectory(tmp_path: Path, trace: Trace) -> None:
    t = trace.time
    pos = np.stack([t, 2 * t, 3 + 0 * t], axis=1)
    out = export_rerun(trace, tmp_path / "sim.rrd", Trajectory(t, pos, trace.quaternion("q")))
    _, batches = _read(out)
    translations = _column(batches["/world/vehicle"], "Transform3D:translation")
    assert np.asarray(translations[-1][0]) == pytest.approx(pos[-1], rel=1e-6)
    assert "/world/path" in batches


def test_a_failed_export_leaves_no_file(
    tmp_path: Path, trace: Trace, monkeypatch: pytest.MonkeyPatch
) -> None:
    import rerun as rr

    def boom(**_: object) -> object:
        raise RuntimeError("interrupted")

    monkeypatch.setattr(rr.Scalars, "columns", boom)
    with pytest.raises(RuntimeError, match="interrupted"):
        export_rerun(trace, tmp_path / "run.rrd")
    assert list(tmp_path.iterdir()) == []


def test_events_of_a_log_that_is_not_a_throw_are_not_called_a_throw(
    tmp_path: Path, trace: Trace
) -> None:
    # issue 22: under a verdict other than "throw" the recording's event texts say what the
    # controller would have done, as the report's legend does, never "tossing" or "recovery"
    from dataclasses import replace

    meta = dict(trace.metadata)
    meta["verdict"] = {**meta["verdict"], "kind": "handling"}
    handled = replace(trace, metadata=meta)
    _, batches = _read(export_rerun(handled, tmp_path / "run.rrd"))
    texts = [t[0] for t in _column(batches["/events"], "TextLog:text")]
    assert texts and not any("tossing" in t or "recovery achieved" in t for t in texts)
    assert any(t.startswith("a: launch the controller would detect") for t in texts)
    _, batches = _read(export_rerun(trace, tmp_path / "thrown.rrd"))
    assert any(
        t[0].startswith("a: tossing detected") for t in _column(batches["/events"], "TextLog:text")
    )


def test_a_trace_sent_in_blocks_records_the_same_rows(
    tmp_path: Path, trace: Trace, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Issue 27: long Traces go to rerun a block of ticks at a time; every entity's
    times and values are those of the Trace sent whole, and a block ends nowhere special
    (997 does not divide the Trace's length)."""
    from flightlog.report import rerun_export

    assert len(trace) % 997 != 0 and len(trace) > 2 * 997
    t = trace.time
    path = Trajectory(t, np.stack([t, 2 * t, 3 + 0 * t], axis=1), trace.quaternion("q"))
    for trajectory in (None, path):
        _, whole = _read(export_rerun(trace, tmp_path / "whole.rrd", trajectory))
        with monkeypatch.context() as m:
            m.setattr(rerun_export, "BLOCK_TICKS", 997)
            _, blocked = _read(export_rerun(trace, tmp_path / "blocked.rrd", trajectory))
        assert set(blocked) == set(whole)
        compared = set()
        for entity, batches in whole.items():
            for name in batches[0].schema.names:
                if name.startswith(("Scalars:", "Transform3D:")) or name == "time":
                    assert _column(blocked[entity], name) == _column(batches, name), (entity, name)
                    compared.add(name)
        assert {"time", "Scalars:scalars", "Transform3D:quaternion"} <= compared
        assert ("Transform3D:translation" in compared) is (trajectory is not None)
        assert len(blocked["/signals/switches"]) > len(whole["/signals/switches"])  # blocks


def test_a_trace_without_ticks_still_declares_its_columns(tmp_path: Path) -> None:
    """Sent in blocks, a Trace of 0 ticks is still one (empty) call per entity, as it was
    sent whole: its chunks declare the timeline and the columns."""
    from controller.trace import TRACE_COLUMNS

    empty = Trace.from_array(np.empty((0, len(TRACE_COLUMNS))))
    _, batches = _read(export_rerun(empty, tmp_path / "empty.rrd"))
    for entity, column in [("/world/vehicle", "Transform3D:quaternion")] + [
        (f"/signals/{g}", "Scalars:scalars") for g in SERIES if g != "altitude"
    ]:
        names = {n for rb in batches[entity] for n in rb.schema.names}
        assert {"time", column} <= names, entity
