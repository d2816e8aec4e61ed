"""The MCAP scan's runs of equal-length messages do exactly what the record walk does."""

from __future__ import annotations

import io
from collections import Counter
from dataclasses import asdict
from typing import Any

import numpy as np
import pytest
from mcap.writer import Writer

import flightlog.importers.mcap.scan as scan_mod
from flightlog.importers.mcap.scan import McapScan


def _file(lengths: dict[int, int], n: int) -> bytes:
    """Channels 1..k interleaved, payload lengths as given, with sequence gaps, a log time
    past the int64 range and one shorter message in the middle of channel 1."""
    buf = io.BytesIO()
    w = Writer(buf, chunk_size=16 * 1024)
    w.start()
    sid = w.register_schema("s", "none", b"")
    for cid in lengths:
        w.register_channel(f"/t{cid}", "none", sid)
    for i in range(n):
        for cid, length in lengths.items():
            t = 1_000 + i
            if cid == 1 and i == 300:
                t = 2**63 + 5  # past int64: counted, dropped
            seq = i + (7 if i > 200 else 0)  # a gap of 7 after message 200
            size = length - 3 if (cid == 1 and i == 500) else length
            w.add_message(cid, t, bytes([i % 251]) * size, t, sequence=seq)
    w.finish()
    return buf.getvalue()


blocks: Counter[bool] = Counter()


def _scan(data: bytes, monkeypatch: pytest.MonkeyPatch, runs: bool) -> tuple[Any, dict]:
    if not runs:
        monkeypatch.setattr(scan_mod, "RUN_MIN", 10**9)
    got: dict[int, list[tuple[int, bytes]]] = {}

    class Block:
        def __init__(self, cid: int) -> None:
            self.cid = cid

        def __call__(self, t: int, payload: bytes) -> None:
            got.setdefault(self.cid, []).append((t, bytes(payload)))

        def add_block(self, t: np.ndarray, rows: np.ndarray) -> None:
            blocks[runs] += 1
            for ti, r in zip(t.tolist(), rows, strict=True):
                got.setdefault(self.cid, []).append((ti, r.tobytes()))

    def plain(cid: int) -> Any:
        return lambda t, p: got.setdefault(cid, []).append((t, bytes(p)))

    s = McapScan(lambda ch, _schema: Block(ch.id) if ch.id % 2 else plain(ch.id))
    report = s.run(io.BytesIO(data), len(data))
    monkeypatch.undo()
    return report, got


@pytest.mark.parametrize(
    "lengths", [{1: 100}, {1: 100, 2: 100}, {1: 100, 2: 60}, {1: 40, 2: 40, 3: 40}]
)
def test_runs_match_the_walk(monkeypatch: pytest.MonkeyPatch, lengths: dict[int, int]) -> None:
    blocks.clear()
    data = _file(lengths, 1200)
    walk, walked = _scan(data, monkeypatch, runs=False)
    run, ran = _scan(data, monkeypatch, runs=True)
    assert ran == walked
    assert asdict(run) == asdict(walk)
    assert walk.bad_time == {1: 1}  # and its message is a gap: 7 + 1
    assert walk.channels[1].seq_gaps == 8
    assert blocks[False] == 0
    # equal lengths interleaved: runs; alternating lengths: the walk (no run of 8)
    assert (blocks[True] > 0) == (len(set(lengths.values())) == 1)
