"""Generators of precisely damaged inputs: a good file from flightlog's own writers, then one
structural change made with the format's own library (``mcap`` records, ``rosbags`` chunk
infos, sqlite, YAML), so the test knows exactly what was broken and what the file declares.
"""

from __future__ import annotations

import io
import json
import re
import sqlite3
import struct
import zlib
from collections.abc import Callable
from pathlib import Path

import pandas as pd
from mcap.records import (
    Chunk,
    DataEnd,
    Footer,
    McapRecord,
    MessageIndex,
    Metadata,
    RecordBuilder,
    Schema,
    Statistics,
)
from mcap.stream_reader import StreamReader, breakup_chunk

from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogMetadata
from tests.hostile.harness import DEFAULT_MEMORY, CliResult, assert_unchanged, run_cli, snapshot

MAGIC = b"\x89MCAP0\r\n"
START_NS = 1_650_000_000_000_000_000


def throw_log(rate: float = 400.0) -> FlightLog:
    """A synthetic throw with IMU and attitude streams (about 1600 + 400 samples)."""
    df = synthetic_throw(rate=rate, noise=0.02, seed=3)
    imu = df[["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]]
    att = df[["t", "q_w", "q_x", "q_y", "q_z"]].iloc[::4].reset_index(drop=True)
    return FlightLog({"imu": imu, "attitude": att}, LogMetadata(start_ns=START_NS))


CANONICAL = [
    "t",
    "acc_x",
    "acc_y",
    "acc_z",
    "gyro_x",
    "gyro_y",
    "gyro_z",
    "q_w",
    "q_x",
    "q_y",
    "q_z",
]


def canonical_table(rate: float = 400.0) -> pd.DataFrame:
    """The synthetic throw as a canonical CSV's table (IMU and attitude)."""
    return synthetic_throw(rate=rate, noise=0.02, seed=3)[CANONICAL].copy()


def run_unchanged(
    args: list[str], cwd: Path, timeout: float = 90.0, memory: int = DEFAULT_MEMORY
) -> CliResult:
    """Run ``flightlog ARGS``; no traceback, and nothing under ``cwd`` changed or added."""
    before = snapshot(cwd)
    result = run_cli(args, cwd=cwd, timeout=timeout, memory=memory)
    assert "Traceback" not in result.stderr + result.stdout, result.stderr
    assert_unchanged(cwd, before)
    return result


def info_json(path: Path, cwd: Path, timeout: float = 90.0, memory: int = DEFAULT_MEMORY) -> dict:
    """``flightlog info PATH --json`` succeeded: its summary, plus ``counts`` per role."""
    result = run_unchanged(["info", str(path), "--json"], cwd, timeout, memory)
    assert result.code == 0, result.stderr
    out: dict = json.loads(result.stdout)
    out["counts"] = {s["role"]: s["count"] for s in out["streams"]}
    return out


# ---- MCAP ---------------------------------------------------------------------------------


def mcap_records(path: Path) -> list[McapRecord]:
    """Every record of an MCAP file, chunks unexpanded, by mcap's own stream reader."""
    with path.open("rb") as fh:
        return list(StreamReader(fh, emit_chunks=True).records)


def write_mcap(records: list[McapRecord], path: Path) -> Path:
    """Write records back; the footer points at the (moved) summary, its CRC unset."""
    out = io.BytesIO()
    out.write(MAGIC)
    summary_start = 0
    after_data_end = False
    for rec in records:
        if isinstance(rec, Footer):
            rec = Footer(summary_start=summary_start, summary_offset_start=0, summary_crc=0)
        elif after_data_end and not summary_start:
            summary_start = out.tell()
        b = RecordBuilder()
        rec.write(b)
        out.write(b.end())
        after_data_end = after_data_end or isinstance(rec, DataEnd)
    out.write(MAGIC)
    path.write_bytes(out.getvalue())
    return path


def content(chunk: Chunk) -> bytes:
    """A chunk's records, inflated."""
    if chunk.compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(
            chunk.data, max_output_size=chunk.uncompressed_size
        )
    if chunk.compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        return bytes(lz4.frame.decompress(chunk.data))
    return chunk.data


def rechunk(chunk: Chunk, records: bytes) -> Chunk:
    """The same chunk holding ``records`` uncompressed, with a correct CRC and size."""
    return Chunk(
        compression="",
        data=records,
        message_end_time=chunk.message_end_time,
        message_start_time=chunk.message_start_time,
        uncompressed_crc=zlib.crc32(records),
        uncompressed_size=len(records),
    )


def record_offsets(records: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, length) of every record in a chunk's content."""
    out, pos = [], 0
    while pos + 9 <= len(records):
        op, length = struct.unpack_from("<BQ", records, pos)
        out.append((pos, op, length))
        pos += 9 + length
    return out


def chunks(records: list[McapRecord]) -> list[int]:
    """Indices (into ``records``) of the data section's chunks."""
    return [i for i, r in enumerate(records) if isinstance(r, Chunk)]


def topic_counts(path: Path) -> dict[str, int]:
    """Messages per topic of an intact file, by mcap's own reader."""
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        counts = summary.statistics.channel_message_counts
        return {summary.channels[c].topic: n for c, n in counts.items()}


def chunk_topic_counts(path: Path, k: int) -> dict[str, int]:
    """Messages per topic in chunk ``k`` (0 = first), by mcap's own chunk parser."""
    recs = mcap_records(path)
    channels: dict[int, str] = {}
    for rec in recs:
        if isinstance(rec, Chunk):
            for r in breakup_chunk(rec):
                if hasattr(r, "topic"):
                    channels[r.id] = r.topic
    chunk = recs[chunks(recs)[k]]
    assert isinstance(chunk, Chunk)
    out: dict[str, int] = {}
    for r in breakup_chunk(chunk):
        if type(r).__name__ == "Message":
            t = channels[r.channel_id]  # type: ignore[attr-defined]
            out[t] = out.get(t, 0) + 1
    return out


def edit_chunk(
    src: Path, dst: Path, k: int, edit: Callable[[bytearray], None], keep_index: bool = True
) -> Path:
    """Rewrite chunk ``k`` (uncompressed, CRC made right again) after ``edit`` of its records;
    ``keep_index`` False drops every message index record (as some writers never write)."""
    recs = mcap_records(src)
    i = chunks(recs)[k]
    chunk = recs[i]
    assert isinstance(chunk, Chunk)
    data = bytearray(content(chunk))
    edit(data)
    recs[i] = rechunk(chunk, bytes(data))
    if not keep_index:
        recs = [r for r in recs if not isinstance(r, MessageIndex)]
    return write_mcap(recs, dst)


def nth_message(records: bytes, m: int) -> int:
    """Offset of the ``m``-th message record in a chunk's content."""
    msgs = [off for off, op, _ in record_offsets(records) if op == 0x05]
    return msgs[m]


def replace_chunk(src: Path, dst: Path, k: int, chunk: Chunk) -> Path:
    """Chunk ``k`` replaced by ``chunk`` (its message indexes kept)."""
    recs = mcap_records(src)
    recs[chunks(recs)[k]] = chunk
    return write_mcap(recs, dst)


def zstd_bomb(total: int) -> bytes:
    """A zstd frame of run-length blocks that inflates to ``total`` zero bytes (4 B per 128
    KiB: 4.3 GB from 128 KiB), with no content size in its header."""
    block = 128 << 10
    out = bytearray(struct.pack("<I", 0xFD2FB528))
    out += bytes([0x00, 0x38])  # no content size, not single-segment; window 128 KiB
    n, rest = divmod(total, block)
    sizes = [block] * n + ([rest] if rest else [])
    for i, size in enumerate(sizes):
        last = 1 if i == len(sizes) - 1 else 0
        header = last | (1 << 1) | (size << 3)  # block type 1: RLE
        out += header.to_bytes(3, "little") + b"\x00"
    return bytes(out)


def bomb_chunk(like: Chunk, inflates_to: int, declared: int) -> Chunk:
    """A zstd chunk that inflates to ``inflates_to`` bytes and declares ``declared``."""
    return Chunk(
        compression="zstd",
        data=zstd_bomb(inflates_to),
        message_end_time=like.message_end_time,
        message_start_time=like.message_start_time,
        uncompressed_crc=0,
        uncompressed_size=declared,
    )


def with_statistics(src: Path, dst: Path, message_count: int, per_channel: int | None) -> Path:
    """The Statistics record's total (and every channel's count) replaced."""
    recs = mcap_records(src)
    for i, r in enumerate(recs):
        if isinstance(r, Statistics):
            counts = dict(r.channel_message_counts)
            if per_channel is not None:
                counts = dict.fromkeys(counts, per_channel)
            recs[i] = Statistics(
                attachment_count=r.attachment_count,
                channel_count=r.channel_count,
                channel_message_counts=counts,
                chunk_count=r.chunk_count,
                message_count=message_count,
                message_end_time=r.message_end_time,
                message_start_time=r.message_start_time,
                metadata_count=r.metadata_count,
                schema_count=r.schema_count,
            )
    return write_mcap(recs, dst)


def with_schema(src: Path, dst: Path, name: str, data: bytes) -> Path:
    """Every copy of schema ``name`` (in chunks and the summary) given definition ``data``."""
    recs = mcap_records(src)

    def swap(rec: McapRecord) -> McapRecord:
        if isinstance(rec, Schema) and rec.name == name:
            return Schema(id=rec.id, name=rec.name, encoding=rec.encoding, data=data)
        return rec

    out: list[McapRecord] = []
    for rec in recs:
        if isinstance(rec, Chunk):
            b = RecordBuilder()
            for r in breakup_chunk(rec):
                swap(r).write(b)
            rec = rechunk(rec, b.end())
        out.append(swap(rec))
    return write_mcap(out, dst)


def with_metadata(src: Path, dst: Path, name: str, values: dict[str, str]) -> Path:
    """Metadata record ``name`` given ``values``."""
    recs = [
        Metadata(name=name, metadata=values) if isinstance(r, Metadata) and r.name == name else r
        for r in mcap_records(src)
    ]
    return write_mcap(recs, dst)


# ---- ROS 1 bags ---------------------------------------------------------------------------


def bag_chunk_infos(path: Path) -> list[tuple[int, dict[str, int]]]:
    """(position, messages per topic) of every chunk, by rosbags' index."""
    from rosbags.rosbag1 import Reader

    with Reader(path) as r:
        topic = {c.id: c.topic for c in r.connections}
        return [
            (ci.pos, {topic[c]: n for c, n in ci.connection_counts.items()})
            for ci in sorted(r.chunk_infos, key=lambda c: c.pos)
        ]


def bag_record(buf: bytes, pos: int) -> tuple[int, int, int]:
    """(header length, data offset, data length) of the ROS 1 record at ``pos``."""
    hl = struct.unpack_from("<I", buf, pos)[0]
    dl = struct.unpack_from("<I", buf, pos + 4 + hl)[0]
    return hl, pos + 8 + hl, dl


def corrupt_bag_chunk(src: Path, dst: Path, pos: int, at: int | None = None) -> Path:
    """16 bytes of the (compressed) data of the chunk at ``pos`` flipped, from byte ``at``
    of the data (default: the middle; an lz4 frame without checksums needs its block
    header hit, ``at=4``, to be noticed at all)."""
    buf = bytearray(src.read_bytes())
    _, data, length = bag_record(bytes(buf), pos)
    start = data + (length // 2 if at is None else at)
    for i in range(start, start + 16):
        buf[i] ^= 0x5A
    dst.write_bytes(bytes(buf))
    return dst


def bad_length_in_bag_chunk(src: Path, dst: Path, pos: int, m: int) -> Path:
    """In the uncompressed chunk at ``pos``, the ``m``-th record's data length made huge."""
    buf = bytearray(src.read_bytes())
    _, data, _ = bag_record(bytes(buf), pos)
    inner = data
    for _ in range(m):
        hl, _, dl = bag_record(bytes(buf), inner)
        inner += 8 + hl + dl
    hl = struct.unpack_from("<I", buf, inner)[0]
    struct.pack_into("<I", buf, inner + 4 + hl, 0x7FFFFFF0)
    dst.write_bytes(bytes(buf))
    return dst


# ---- ROS 2 bags ---------------------------------------------------------------------------


def set_yaml_count(bag: Path, topic: str | None, value: str) -> None:
    """A topic's ``message_count`` in ``metadata.yaml`` (None: the bag's total) set to
    ``value`` (text, so it may be anything)."""
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    if topic is None:
        new = re.sub(r"(?m)^(  message_count: )\d+", rf"\g<1>{value}", text, count=1)
    else:
        pattern = rf"(- message_count: )\d+(\n\s+topic_metadata:\n\s+name: {re.escape(topic)}\n)"
        new = re.sub(pattern, rf"\g<1>{value}\g<2>", text)
    assert new != text, f"no count for {topic} in {meta}"
    meta.write_text(new)


def delete_rows(bag: Path, topic: str, n: int) -> None:
    """Delete ``n`` messages of ``topic`` from a sqlite3 bag's storage (the middle ones)."""
    db = next(bag.glob("*.db3"))
    with sqlite3.connect(db) as con:
        (tid,) = con.execute("SELECT id FROM topics WHERE name = ?", (topic,)).fetchone()
        ids = [r[0] for r in con.execute("SELECT id FROM messages WHERE topic_id = ?", (tid,))]
        mid = len(ids) // 2
        gone = ids[mid : mid + n]
        con.executemany("DELETE FROM messages WHERE id = ?", [(i,) for i in gone])
    con.close()
