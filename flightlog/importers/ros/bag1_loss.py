"""What a damaged ROS 1 bag lost, for :mod:`flightlog.importers.ros.bag1_salvage`: exact per topic
when the
bag's index survived (its chunk-info records count every connection's messages per
chunk), estimated from the bag header when the bag was cut short before its index.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from flightlog.importers.limits import shortfall

if TYPE_CHECKING:  # bag1_salvage imports this module when it reports
    from flightlog.importers.ros.bag1_salvage import ChunkInfo, Salvage


def rel_s(ns: int | None, start: int) -> str:
    return "?" if ns is None else f"{(ns - start) * 1e-9:.3f}"


def indexed_loss(
    s: Salvage, infos: list[ChunkInfo], why: str, start: int
) -> tuple[str, dict[str, Any]]:
    """The warning and numbers when the index survived: exact, per topic."""

    def by_topic(pairs: list[tuple[int, int]]) -> dict[str, int]:
        out: dict[str, int] = {}
        for cid, n in pairs:
            name = s.conns[cid].topic if cid in s.conns else f"connection {cid}"
            out[name] = out.get(name, 0) + n
        return out

    declared = by_topic([kv for ci in infos for kv in ci.counts.items()])
    read = by_topic(list(s.read.items()))
    short = shortfall(read, declared, "the bag index", s.budget.file_bytes)
    parts = [f"damaged ROS 1 bag, read front to back (rosbags: {why or 'failed'})"]
    parts += [f"chunk at byte {c.pos}: {c.reason}" for c in s.lost]
    total = sum(declared.values())
    lost_pos = {c.pos for c in s.lost}
    gone = [ci for ci in infos if ci.pos in lost_pos]
    parts.append(f"recovered {s.messages} of {total} messages ({s.chunks} intact chunks)")
    if short is not None:
        parts.append(short.text())
    if gone:
        t0, t1 = min(c.start_ns for c in gone), max(c.end_ns for c in gone)
        parts.append(f"lost log time within t = {rel_s(t0, start)} s to {rel_s(t1, start)} s")
    numbers: dict[str, Any] = {
        "truncated": False,
        "size": s.budget.file_bytes,
        "chunks_recovered": s.chunks,
        "chunks_lost": len(s.lost),
        "messages_recovered": s.messages,
        "messages_lost": short.lost if short is not None else 0,
        "exact": True,
        "per_topic": short.numbers() if short is not None else None,
    }
    return "; ".join(parts), numbers


def truncated_loss(
    s: Salvage, size: int, pos: int, header: tuple[int | None, int | None], cut: int
) -> tuple[str, dict[str, Any]]:
    """The warning and numbers of a bag without an index: the loss estimated."""
    chunk_count, index_pos = header
    kept = s.messages - cut
    text = (
        f"truncated ROS 1 bag (no index): the file has {size} bytes and its last complete "
        f"record ends at byte {pos}; {kept} messages in {s.chunks} intact chunks recovered"
    )
    if cut:
        text += f", {cut} more salvaged from the cut-off chunk"
    text += "".join(f"; chunk at byte {c.pos}: {c.reason}" for c in s.lost)
    est: int | None = None
    if chunk_count:
        text += (
            f"; lost {max(chunk_count - s.chunks, 0)} of {chunk_count} chunks (per the bag header)"
        )
    if index_pos and index_pos > pos and kept and s.first_chunk is not None:
        per_byte = kept / max(pos - s.first_chunk, 1)
        est = max(round((index_pos - pos) * per_byte) - cut, 0)
        text += (
            f", about {est} messages (estimated from the {index_pos - pos} bytes missing before "
            "the index position the bag header gives)"
        )
    elif not chunk_count:
        text += "; the bag header does not say how much data there was: the loss is uncounted"
    numbers: dict[str, Any] = {
        "truncated": True,
        "end_offset": pos,
        "size": size,
        "chunks_recovered": s.chunks,
        "chunks_in_header": chunk_count,
        "messages_recovered": s.messages,
        "messages_lost": est,
        "exact": False,
        "lost_from_ns": s.last_ns,
    }
    return text, numbers
