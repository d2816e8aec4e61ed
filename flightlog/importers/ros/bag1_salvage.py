"""Recover the intact part of a ROS 1 bag that rosbags cannot read.

A ROS 1 bag (format 2.0) is a sequence of records ``<header_len><header><data_len><data>``;
messages live in chunk records (``op=0x05``, compression ``none``, ``bz2`` or
``lz4``) that also carry each connection's definition the first time it is
used, each chunk followed by index-data records (the offset of every message
in it).  The index (connection and chunk-info records, with every chunk's
position and per-connection message count) is written last, at the position
the bag header gives.  rosbags stops at the first damage: a bag cut short
(no index), one corrupt bz2 chunk, a bad record length.

This reader takes the index first when it survived (its connections, so the
definitions lost with a damaged chunk are still known, and its counts), then
walks the chunks from the front: every chunk that inflates is dispatched; a
damaged one is skipped, and the walk resynchronises at the next chunk the
index lists; a record inside a chunk that cannot be one stops that chunk's
walk, and the messages its index data lists after it are read at their
offsets.  What was lost is then exact (per topic, from the index) or, for a
bag cut short, estimated: the bag header says how many chunks the bag had and
where its index starts.  Decompression is bounded by
:class:`flightlog.importers.limits.InflateBudget`.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from flightlog.errors import LogFormatError
from flightlog.importers.assemble import Plan, build_log
from flightlog.importers.limits import InflateBudget, InflateError
from flightlog.importers.ros.decode import normalize_type
from flightlog.importers.ros.fixedblock import fast_decode
from flightlog.importers.ros.wiring import BAG1_MAGIC, Wiring
from flightlog.log.types import FlightLog
from flightlog.progress import progress

_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
OP_MSG, OP_BAG_HEADER, OP_INDEX_DATA, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = (
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
    0x07,
)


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


def _op(f: dict[str, bytes]) -> int:
    op = f.get("op")
    return op[0] if op else 0


_TIME = struct.Struct("<II")


def _time(value: bytes) -> int:
    sec, nsec = _TIME.unpack(value)
    return int(sec) * 1_000_000_000 + int(nsec)


@dataclass
class ChunkInfo:
    """A chunk as the index lists it."""

    pos: int
    start_ns: int
    end_ns: int
    counts: dict[int, int]  # connection id -> messages


@dataclass
class _Conn:
    topic: str
    handler: Callable[[int, bytes], None] | None


@dataclass
class LostChunk:
    """A chunk whose messages could not (all) be read."""

    pos: int
    reason: str
    salvaged: int = 0


@dataclass
class Salvage:
    path: Path
    plan: Plan
    budget: InflateBudget
    wiring: Wiring = field(init=False)
    conns: dict[int, _Conn] = field(default_factory=dict)
    read: dict[int, int] = field(default_factory=dict)  # connection id -> messages
    chunks: int = 0
    last_ns: int | None = None
    first_chunk: int | None = None
    lost: list[LostChunk] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.wiring = Wiring(self.plan)
        self.store = get_typestore(Stores.EMPTY)

    @property
    def messages(self) -> int:
        return sum(self.read.values())

    def connection(self, fields: dict[str, bytes], data: bytes) -> None:
        """Register a connection record (skipped with a warning when its definition is damaged)."""
        from rosbags.typesys import get_types_from_msg

        try:
            cid = _U32.unpack(fields["conn"])[0]
        except (KeyError, struct.error):
            return
        if cid in self.conns:
            return
        topic = fields.get("topic", b"?").decode("utf-8", "replace")
        try:
            info = _fields(data)
            name = normalize_type(info["type"].decode())
            pkg, _, typ = name.rpartition("/")
            rtype = f"{pkg}/msg/{typ}"
            self.store.register(get_types_from_msg(info["message_definition"].decode(), rtype))
            fast = fast_decode(rtype, info.get("md5sum", b"").decode())
        except Exception as err:  # whatever a garbled definition makes the parser raise
            self.warnings.append(
                f"{topic}: connection {cid} has a damaged message definition "
                f"({type(err).__name__}); its messages were skipped"
            )
            self.conns[cid] = _Conn(topic, None)
            return
        store = self.store

        def decode(raw: bytes) -> Any:
            return store.deserialize_ros1(raw, rtype)

        self.conns[cid] = _Conn(topic, self.wiring.connect(topic, rtype, decode, fast))

    def record(self, f: dict[str, bytes], d: bytes) -> bool:
        """Dispatch one record of a chunk's content; False when it cannot be one."""
        op = _op(f)
        if op == OP_CONNECTION:
            self.connection(f, d)
            return True
        if op != OP_MSG:
            return False
        try:
            cid = _U32.unpack(f["conn"])[0]
            t = _time(f["time"])
        except (KeyError, struct.error):
            return False
        conn = self.conns.get(cid)
        if conn is not None and conn.handler is not None:
            conn.handler(t, d)
        self.read[cid] = self.read.get(cid, 0) + 1
        self.last_ns = t if self.last_ns is None else max(self.last_ns, t)
        return True

    def chunk_content(self, content: bytes) -> tuple[int, int]:
        """Dispatch the records of a decompressed chunk; (messages, bytes walked)."""
        before = self.messages
        pos = 0
        while (rec := _record_at(content, pos)) is not None:
            f, d, end = rec
            if not self.record(f, d):
                break
            pos = end
        return self.messages - before, pos

    def from_offsets(self, content: bytes, stop: int, index_data: bytes) -> int:
        """Messages an index-data record lists at or after ``stop``, read at their offsets."""
        before = self.messages
        for k in range(len(index_data) // 12):
            off = _U32.unpack_from(index_data, 12 * k + 8)[0]
            rec = _record_at(content, off) if off >= stop else None
            if rec is not None and _op(rec[0]) == OP_MSG:
                self.record(rec[0], rec[1])
        return self.messages - before


def _bag_header(buf: bytes) -> tuple[int | None, int | None]:
    """(chunk count, index position) from the bag header record, None where unknown."""
    rec = _record_at(buf, len(BAG1_MAGIC))
    if rec is None or _op(rec[0]) != OP_BAG_HEADER:
        return None, None
    f = rec[0]
    try:
        count = _U32.unpack(f["chunk_count"])[0] or None
        index = _U64.unpack(f["index_pos"])[0] or None
    except (KeyError, struct.error):
        return None, None
    return count, index


def _read_index(buf: bytes, pos: int, s: Salvage) -> list[ChunkInfo] | None:
    """The index at ``pos``: its connections go to ``s``; its chunk infos, None if damaged."""
    infos: list[ChunkInfo] = []
    while (rec := _record_at(buf, pos)) is not None:
        f, d, pos = rec
        op = _op(f)
        if op == OP_CONNECTION:
            s.connection(f, d)
        elif op == OP_CHUNK_INFO:
            try:
                counts = {
                    _U32.unpack_from(d, 8 * k)[0]: _U32.unpack_from(d, 8 * k + 4)[0]
                    for k in range(len(d) // 8)
                }
                infos.append(
                    ChunkInfo(
                        _U64.unpack(f["chunk_pos"])[0],
                        _time(f["start_time"]),
                        _time(f["end_time"]),
                        counts,
                    )
                )
            except (KeyError, struct.error):
                return None
        else:
            return None
    if pos != len(buf) or not infos:
        return None
    return sorted(infos, key=lambda c: c.pos)


def _walk(s: Salvage, buf: bytes, end: int, resync: list[int], bar: Any) -> int:
    """Read records from the first after the bag header up to ``end``; returns where the
    walk stopped (``end`` unless the bag is cut short and no index says where to go on)."""
    pos = len(BAG1_MAGIC)
    open_chunk: tuple[bytes, int, LostChunk | None] | None = None  # content, stop, loss
    while pos < end:
        rec = _record_at(buf, pos)
        op = _op(rec[0]) if rec is not None else 0
        if rec is None or op not in (
            OP_BAG_HEADER,
            OP_CHUNK,
            OP_INDEX_DATA,
            OP_CHUNK_INFO,
            OP_CONNECTION,
        ):
            nxt = next((p for p in resync if p > pos), None)
            if nxt is None:
                return pos
            s.lost.append(LostChunk(pos, f"unreadable records up to byte {nxt}"))
            bar.advance(nxt - pos)
            pos, open_chunk = nxt, None
            continue
        f, d, rec_end = rec
        if op == OP_CHUNK:
            s.first_chunk = pos if s.first_chunk is None else s.first_chunk
            open_chunk = _chunk(s, pos, f, d)
        elif op == OP_INDEX_DATA and open_chunk is not None:
            content, stop, lost = open_chunk
            if lost is not None:
                lost.salvaged += s.from_offsets(content, stop, d)
        elif op == OP_CONNECTION:
            s.connection(f, d)
        bar.advance(rec_end - pos)
        pos = rec_end
    return pos


def _chunk(
    s: Salvage, pos: int, f: dict[str, bytes], d: bytes
) -> tuple[bytes, int, LostChunk | None] | None:
    """Inflate and dispatch one chunk; (content, where its walk stopped, its loss or None)."""
    try:
        kind = f["compression"].decode("ascii")
        content = s.budget.inflate(kind, d)  # bz2/lz4 end themselves; "size" is not trusted
    except (KeyError, struct.error, UnicodeDecodeError, InflateError) as err:
        s.lost.append(LostChunk(pos, f"chunk could not be decompressed: {err}"))
        return None
    n, stop = s.chunk_content(content)
    if stop < len(content):
        lost = LostChunk(pos, f"a damaged record at byte {stop} of its {len(content)} bytes", n)
        s.lost.append(lost)
        return content, stop, lost
    s.chunks += 1
    return content, stop, None


def salvage(path: Path, plan: Plan, show: bool, why: str = "") -> FlightLog:
    """Read what is intact of the ROS 1 bag ``path`` (see the module docstring); ``why`` is
    what stopped rosbags."""
    buf = path.read_bytes()  # the file, as it is: nothing here is sized by a declared length
    if not buf.startswith(BAG1_MAGIC):
        raise LogFormatError(path, "not a ROS 1 bag (bad magic)")
    s = Salvage(path, plan, InflateBudget(len(buf)))
    chunk_count, index_pos = _bag_header(buf)
    infos = _read_index(buf, index_pos, s) if index_pos and index_pos < len(buf) else None
    end = index_pos if infos is not None and index_pos else len(buf)
    resync = [c.pos for c in infos] if infos else []
    with progress(f"salvaging {path.name}", len(buf), show, unit="B") as bar:
        stopped = _walk(s, buf, end, resync, bar)
        cut = _salvage_cut(s, buf, stopped) if stopped < end else 0
    s.wiring.finish()
    if not s.wiring.sinks:
        raise LogFormatError(
            path,
            f"damaged ROS 1 bag ({why}): no intact chunk with a usable topic"
            if why and infos is not None
            else f"truncated ROS 1 bag: no intact chunk with a usable topic "
            f"before byte {stopped} of {len(buf)}",
        )
    log = build_log(path, "ros1bag", s.wiring.sinks, s.wiring.types, plan)
    from flightlog.importers.ros.bag1_loss import indexed_loss, rel_s, truncated_loss

    if infos is not None:
        text, lost = indexed_loss(s, infos, why, log.metadata.start_ns)
    else:
        text, lost = truncated_loss(s, len(buf), stopped, (chunk_count, index_pos), cut)
        text += f"; lost log time from t = {rel_s(s.last_ns, log.metadata.start_ns)} s to the "
        text += "end of the recording"
    log.metadata.warnings.insert(0, text)
    log.metadata.warnings[1:1] = s.warnings
    log.metadata.extra["lost"] = lost
    return log


@dataclass(frozen=True)
class RawConnection:
    """A connection of a damaged bag as its records give it, for a lossless copy."""

    topic: str
    msgtype: str
    """rosbags spelling, ``pkg/msg/Type``."""
    definition: str
    md5: str


@dataclass
class _RawSalvage(Salvage):
    """The walk of :func:`salvage`, keeping the raw messages of ``topics`` undecoded."""

    topics: frozenset[str] = frozenset()
    raw: dict[int, RawConnection] = field(default_factory=dict)
    kept: list[tuple[int, int, bytes]] = field(default_factory=list)

    def connection(self, fields: dict[str, bytes], data: bytes) -> None:
        try:
            cid = _U32.unpack(fields["conn"])[0]
        except (KeyError, struct.error):
            return
        if cid in self.conns:
            return
        topic = fields.get("topic", b"?").decode("utf-8", "replace")
        handler: Callable[[int, bytes], None] | None = None
        if topic in self.topics:
            try:
                info = _fields(data)
                pkg, _, typ = normalize_type(info["type"].decode()).rpartition("/")
                definition = info["message_definition"].decode()
                md5 = info.get("md5sum", b"").decode()
            except (KeyError, UnicodeDecodeError):
                pass  # a damaged definition: the import's warning names the topic already
            else:
                self.raw[cid] = RawConnection(topic, f"{pkg}/msg/{typ}", definition, md5)

                def handler(t: int, d: bytes, cid: int = cid) -> None:
                    self.kept.append((t, cid, d))

        self.conns[cid] = _Conn(topic, handler)


class _Quiet:
    def advance(self, n: int) -> None:
        pass


def salvage_raw(
    path: Path, topics: set[str]
) -> tuple[dict[int, RawConnection], list[tuple[int, int, bytes]]]:
    """Every message of ``topics`` that :func:`salvage` recovers from the damaged bag
    ``path``, undecoded: the connections by id, and ``(log_ns, connection id, payload)``
    in time order.  ``convert`` carries them where rosbags would stop at the damage."""
    buf = path.read_bytes()
    s = _RawSalvage(path, Plan(), InflateBudget(len(buf)), topics=frozenset(topics))
    _, index_pos = _bag_header(buf)
    infos = _read_index(buf, index_pos, s) if index_pos and index_pos < len(buf) else None
    end = index_pos if infos is not None and index_pos else len(buf)
    stopped = _walk(s, buf, end, [c.pos for c in infos] if infos else [], _Quiet())
    if stopped < end:
        _salvage_cut(s, buf, stopped)
    s.kept.sort(key=lambda m: m[0])
    return s.raw, s.kept


def _salvage_cut(s: Salvage, buf: bytes, pos: int) -> int:
    """Messages recovered from the cut-off record at ``pos`` (0 unless it is a chunk)."""
    if pos + 4 > len(buf):
        return 0
    hl = _U32.unpack_from(buf, pos)[0]
    if pos + 8 + hl > len(buf):
        return 0
    f = _fields(buf[pos + 4 : pos + 4 + hl])
    if _op(f) != OP_CHUNK:
        return 0
    try:
        kind = f["compression"].decode("ascii")
        content = s.budget.inflate(kind, buf[pos + 8 + hl :], complete=False)
    except (KeyError, UnicodeDecodeError, InflateError):
        return 0
    n, _ = s.chunk_content(content)
    return n
