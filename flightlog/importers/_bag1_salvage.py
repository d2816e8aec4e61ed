"""Recover the intact part of a ROS 1 bag whose index is gone (a truncated recording).

A ROS 1 bag (format 2.0) is a sequence of records ``<header_len><header><data_len><data>``;
messages live in chunk records (``op=0x05``, compression ``none``, ``bz2`` or
``lz4``) that also carry each connection's definition the first time it is
used.  The index (connection and chunk-info records) is written last, so a
bag cut short cannot be opened by rosbags.  This reader walks the chunks from
the front, decodes every complete one, salvages the complete messages at the
start of a cut-off chunk (bz2 and lz4 decompress incrementally), and reports
what was lost: the bag header written at the start says how many chunks the
bag had when it was closed, so the number of lost chunks is exact and the
number of lost messages is estimated from the mean chunk.
"""

from __future__ import annotations

import bz2
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightlog.errors import LogFormatError
from flightlog.importers._assemble import Plan, build_log
from flightlog.importers._fixedblock import fast_decode
from flightlog.importers._ros import normalize_type
from flightlog.importers.rosbag import BAG1_MAGIC, Wiring
from flightlog.progress import progress
from flightlog.types import FlightLog

_U32 = struct.Struct("<I")


def _fields(header: bytes) -> dict[str, bytes]:
    """``name=value`` fields of a record header."""
    out: dict[str, bytes] = {}
    pos = 0
    while pos + 4 <= len(header):
        n = _U32.unpack_from(header, pos)[0]
        name, _, value = header[pos + 4 : pos + 4 + n].partition(b"=")
        out[name.decode("ascii", "replace")] = value
        pos += 4 + n
    return out


def _record_at(buf: bytes, pos: int) -> tuple[dict[str, bytes], bytes, int] | None:
    """The complete record at ``pos``: (header fields, data, end offset), None if cut off."""
    if pos + 4 > len(buf):
        return None
    hl = _U32.unpack_from(buf, pos)[0]
    if pos + 8 + hl > len(buf):
        return None
    dl = _U32.unpack_from(buf, pos + 4 + hl)[0]
    end = pos + 8 + hl + dl
    if end > len(buf):
        return None
    return _fields(buf[pos + 4 : pos + 4 + hl]), buf[pos + 8 + hl : end], end


def _decompress(kind: str, data: bytes, complete: bool) -> bytes:
    if kind == "none":
        return data
    if kind == "bz2":
        return bz2.decompress(data) if complete else bz2.BZ2Decompressor().decompress(data)
    if kind == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        if complete:
            return bytes(lz4.frame.decompress(data))
        return bytes(lz4.frame.LZ4FrameDecompressor().decompress(data))
    raise ValueError(f"unsupported chunk compression {kind!r}")


@dataclass
class _Conn:
    topic: str
    msgtype: str
    handler: Callable[[int, bytes], None] | None


class _Salvage:
    def __init__(self, path: Path, plan: Plan) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.path = path
        self.wiring = Wiring(plan)
        self.store = get_typestore(Stores.EMPTY)
        self.conns: dict[int, _Conn] = {}
        self.chunks = self.messages = 0
        self.last_ns: int | None = None
        self.first_chunk: int | None = None

    def connection(self, fields: dict[str, bytes], data: bytes) -> None:
        from rosbags.typesys import get_types_from_msg

        cid = _U32.unpack(fields["conn"])[0]
        if cid in self.conns:
            return
        info = _fields(data)
        topic = fields["topic"].decode()
        name = normalize_type(info["type"].decode())
        pkg, _, typ = name.rpartition("/")
        rtype = f"{pkg}/msg/{typ}"
        self.store.register(get_types_from_msg(info["message_definition"].decode(), rtype))
        fast = fast_decode(rtype, info.get("md5sum", b"").decode())
        store = self.store

        def decode(raw: bytes) -> Any:
            return store.deserialize_ros1(raw, rtype)

        self.conns[cid] = _Conn(topic, rtype, self.wiring.connect(topic, rtype, decode, fast))

    def chunk_content(self, content: bytes) -> tuple[int, int]:
        """Dispatch the records of a decompressed chunk; (messages, bytes used)."""
        n = pos = 0
        while (rec := _record_at(content, pos)) is not None:
            f, d, pos = rec
            op = f.get("op", b"\x00")[0]
            if op == 0x07:
                self.connection(f, d)
            elif op == 0x02:
                cid = _U32.unpack(f["conn"])[0]
                sec, nsec = struct.unpack("<II", f["time"])
                t = sec * 1_000_000_000 + nsec
                conn = self.conns.get(cid)
                if conn is not None and conn.handler is not None:
                    conn.handler(t, d)
                self.last_ns = t if self.last_ns is None else max(self.last_ns, t)
                n += 1
        return n, pos


def salvage(path: Path, plan: Plan, show: bool) -> FlightLog:
    """Read what is intact of the index-less ROS 1 bag ``path`` (see the module docstring)."""
    buf = path.read_bytes()
    if not buf.startswith(BAG1_MAGIC):
        raise LogFormatError(path, "not a ROS 1 bag (bad magic)")
    s = _Salvage(path, plan)
    pos = len(BAG1_MAGIC)
    chunk_count: int | None = None
    index_pos: int | None = None
    cut: tuple[int, int] | None = None  # (offset, messages salvaged from the cut chunk)
    try:
        with progress(f"salvaging {path.name}", len(buf), show, unit="B") as bar:
            while (rec := _record_at(buf, pos)) is not None:
                f, d, end = rec
                op = f.get("op", b"\x00")[0]
                if op == 0x03 and "chunk_count" in f:
                    chunk_count = _U32.unpack(f["chunk_count"])[0] or None
                    index_pos = struct.unpack("<Q", f["index_pos"])[0] or None
                elif op == 0x05:
                    s.first_chunk = pos if s.first_chunk is None else s.first_chunk
                    n, _ = s.chunk_content(_decompress(f["compression"].decode(), d, complete=True))
                    s.chunks += 1
                    s.messages += n
                elif op == 0x07:
                    s.connection(f, d)
                bar.advance(end - pos)
                pos = end
            if pos < len(buf):
                cut = (pos, _salvage_cut(s, buf, pos))
    except (KeyError, ValueError, OSError, EOFError, struct.error) as err:
        raise LogFormatError(path, f"damaged ROS 1 bag at byte {pos}: {err}") from err
    s.wiring.finish()
    if not s.wiring.sinks:
        raise LogFormatError(
            path,
            f"truncated ROS 1 bag: no intact chunk with a usable topic "
            f"before byte {pos} of {len(buf)}",
        )
    log = build_log(path, "ros1bag", s.wiring.sinks, s.wiring.types, plan)
    salvaged = cut[1] if cut else 0
    text, est = _loss(s, len(buf), pos, (chunk_count, index_pos), salvaged, log.metadata.start_ns)
    log.metadata.warnings.insert(0, text)
    log.metadata.extra["lost"] = {
        "truncated": True,
        "end_offset": pos,
        "size": len(buf),
        "chunks_recovered": s.chunks,
        "chunks_in_header": chunk_count,
        "messages_recovered": s.messages + salvaged,
        "messages_lost": est,
        "exact": False,
        "lost_from_ns": s.last_ns,
    }
    return log


def _salvage_cut(s: _Salvage, buf: bytes, pos: int) -> int:
    """Messages recovered from the cut-off record at ``pos`` (0 unless it is a chunk)."""
    if pos + 4 > len(buf):
        return 0
    hl = _U32.unpack_from(buf, pos)[0]
    if pos + 8 + hl > len(buf):
        return 0
    f = _fields(buf[pos + 4 : pos + 4 + hl])
    if f.get("op", b"\x00")[:1] != b"\x05":
        return 0
    try:
        content = _decompress(f["compression"].decode(), buf[pos + 8 + hl :], complete=False)
    except (ValueError, OSError, EOFError, RuntimeError):
        return 0
    n, _ = s.chunk_content(content)
    return n


def _loss(
    s: _Salvage, size: int, pos: int, header: tuple[int | None, int | None], cut: int, start: int
) -> tuple[str, int | None]:
    """The warning line and the estimated number of lost messages (None: unknown)."""
    chunk_count, index_pos = header
    lost_from = "?" if s.last_ns is None else f"{(s.last_ns - start) * 1e-9:.3f}"
    text = (
        f"truncated ROS 1 bag (no index): the file has {size} bytes and its last complete "
        f"record ends at byte {pos}; {s.messages} messages in {s.chunks} intact chunks recovered"
    )
    if cut:
        text += f", {cut} more salvaged from the cut-off chunk"
    est: int | None = None
    if chunk_count:
        text += (
            f"; lost {max(chunk_count - s.chunks, 0)} of {chunk_count} chunks (per the bag header)"
        )
    if index_pos and index_pos > pos and s.messages and s.first_chunk is not None:
        per_byte = s.messages / max(pos - s.first_chunk, 1)
        est = max(round((index_pos - pos) * per_byte) - cut, 0)
        text += (
            f", about {est} messages (estimated from the {index_pos - pos} bytes missing before "
            "the index position the bag header gives)"
        )
    elif not chunk_count:
        text += "; the bag header does not say how much data there was: the loss is uncounted"
    return text + f"; lost log time from t = {lost_from} s to the end of the recording", est
