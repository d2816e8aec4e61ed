"""A forward, recovering scan of an MCAP file's records (no seeking, no summary needed).

The stock readers either need the summary at the end of the file (the seeking
reader) or stop with an exception at the first damaged record.  This scan reads
records front to back, decodes messages inside each chunk with a tight
``struct`` loop (the per-message hot path), and when the file stops making
sense -- truncated mid-record, a chunk failing its CRC or decompression, a
record inside a chunk whose length runs past the chunk -- it keeps everything
intact before (and, for damaged chunks, after) and records what was lost in a
:class:`ScanReport`: the byte offset, the lost chunk's log time range and size
from its header, and messages salvaged from a partial chunk.

Every chunk is checked against the message index records that follow it
(their per-channel counts are what the chunk declares): messages the index
lists past a damaged record are read at their indexed offsets, and whatever is
still missing is reported with the index's numbers.  Decompression is bounded
by :class:`flightlog.importers.limits.InflateBudget`; a log time past the int64 range is counted
and its message dropped.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
import numpy.typing as npt
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.records import Channel, Metadata, Schema, Statistics

from flightlog.importers.limits import NS_MAX, InflateBudget, InflateError

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (
    0x01,
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
)
OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F
IN_CHUNK = (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE)
"""The only records a chunk may hold."""
_RECORD_ERRORS = (McapError, struct.error, UnicodeDecodeError, ValueError, EOFError, KeyError)
"""What the ``mcap`` record parsers raise on a damaged record body."""
_MSG = struct.Struct("<HIQ")  # channel_id, sequence, log_time (publish_time follows)
_LEN = struct.Struct("<Q")

Handler = Callable[[int, bytes], None]
"""Receives ``(log_time_ns, payload)`` of one message on a channel.  A handler with an
``add_block(log_ns, payloads)`` method (``(k,)`` int64, ``(k, length)`` uint8) receives a
run of equal-length messages in one call instead."""
RUN_MIN = 8
"""Fewest equal-length message records dispatched as one run (:meth:`McapScan._run`)."""
RUN_BACKOFF = 64
"""Records walked one by one after a failed run before another is tried (mixed chunks)."""


@dataclass
class LostChunk:
    """A chunk whose messages could not (all) be read."""

    offset: int
    reason: str
    start_ns: int | None = None
    end_ns: int | None = None
    uncompressed_size: int | None = None
    salvaged_messages: int = 0
    salvaged_bytes: int = 0
    last_salvaged_ns: int | None = None
    indexed: int | None = None  # messages the chunk's message indexes list
    missing_ns: tuple[int, int] | None = None  # log times of the indexed messages not read


@dataclass
class ChannelCount:
    """Per-channel message bookkeeping (for the loss report)."""

    messages: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    last_seq: int = 0
    seq_gaps: int = 0  # messages missing according to the publisher's sequence numbers


@dataclass
class ScanReport:
    """What a scan saw: sizes, damage, and the file's own statistics if it had any."""

    size: int
    end_offset: int = 0
    truncated: bool = False
    footer: bool = False
    chunks: int = 0
    chunk_record_bytes: int = 0
    chunk_messages: int = 0
    lost: list[LostChunk] = field(default_factory=list)
    statistics: Statistics | None = None
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    channels: dict[int, ChannelCount] = field(default_factory=dict)
    indexed: dict[int, int] = field(default_factory=dict)  # per channel, from message indexes
    bad_time: dict[int, int] = field(default_factory=dict)  # per channel, log time past int64
    bad_records: list[str] = field(default_factory=list)

    @property
    def messages(self) -> int:
        """Messages read (all channels)."""
        return sum(c.messages for c in self.channels.values())


@dataclass(frozen=True, slots=True)
class _Run:
    """``k`` message records of ``stride`` bytes from byte ``pos`` of ``data``; ``sel``:
    those of one channel (None: all)."""

    data: bytes
    pos: int
    stride: int
    k: int
    sel: npt.NDArray[np.bool_] | None


def _stream(data: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(data))


@dataclass
class _Open:
    """The chunk just read, until the message index records after it have been seen."""

    offset: int
    read: int
    lost: LostChunk | None
    data: bytes | None = None  # kept only when a damaged record stopped the walk
    start_ns: int | None = None
    end_ns: int | None = None
    stop: int = 0
    indexed: int = 0
    has_index: bool = False


class McapScan:
    """Scan one MCAP stream, calling back on schemas, channels, metadata and messages.

    ``on_channel`` is called once per channel (with its schema, or None) before
    the channel's first message; it returns the handler for the channel's
    messages or None to skip them.
    """

    def __init__(
        self,
        on_channel: Callable[[Channel, Schema | None], Handler | None],
        on_metadata: Callable[[Metadata], None] | None = None,
        advance: Callable[[float], None] | None = None,
    ) -> None:
        self._on_channel = on_channel
        self._on_metadata = on_metadata
        self._advance = advance or (lambda n: None)
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.handlers: dict[int, Handler | None] = {}
        self._open: _Open | None = None
        self._budget = InflateBudget(0)

    # ---- records --------------------------------------------------------------

    def _schema_or_channel(self, op: int, body: bytes, report: ScanReport) -> None:
        try:
            rec = (Schema if op == OP_SCHEMA else Channel).read(_stream(body))
        except _RECORD_ERRORS as err:
            what = "schema" if op == OP_SCHEMA else "channel"
            report.bad_records.append(f"a damaged {what} record was skipped ({err or 'short'})")
            return
        if isinstance(rec, Schema):
            self.schemas[rec.id] = rec
        elif rec.id not in self.channels:
            self.channels[rec.id] = rec
            schema = self.schemas.get(rec.schema_id) if rec.schema_id else None
            self.handlers[rec.id] = self._on_channel(rec, schema)

    def _records(self, data: bytes, report: ScanReport) -> tuple[int, int, int | None]:
        """Dispatch the records in ``data`` (chunk content): (bytes walked, messages, last
        log time).  The walk stops at a record that cannot be one (a length past the end,
        an opcode a chunk cannot hold, a message too short for its header).

        Runs of at least :data:`RUN_MIN` message records of one length (an IMU channel's
        chunk) are dispatched by :meth:`_run` in one numpy pass; the rest record by record.
        """
        pos, n, count, last = 0, len(data), 0, None
        handlers, counts, bad_time = self.handlers, report.channels, report.bad_time
        unpack_len, unpack_msg = _LEN.unpack_from, _MSG.unpack_from
        walk = 0  # records to walk one by one before a run is tried again
        while pos + 9 <= n:
            op = data[pos]
            end = pos + 9 + unpack_len(data, pos + 1)[0]
            if end > n or op not in IN_CHUNK:
                break
            if op == OP_MESSAGE:
                if end < pos + 31:
                    break
                if walk <= 0 and n - pos >= RUN_MIN * (end - pos):
                    k, got, t = self._run(data, pos, end - pos, report)
                    if k:
                        pos += k * (end - pos)
                        count += got
                        last = t if t is not None else last
                        continue
                    walk = RUN_BACKOFF
                walk -= 1
                cid, seq, log_ns = unpack_msg(data, pos + 9)
                if log_ns > NS_MAX:
                    bad_time[cid] = bad_time.get(cid, 0) + 1
                    pos = end
                    continue
                c = counts.get(cid)
                if c is None:
                    c = counts[cid] = ChannelCount(first_ns=log_ns)
                c.messages += 1
                c.last_ns = log_ns
                if seq and c.last_seq and seq > c.last_seq + 1:
                    c.seq_gaps += seq - c.last_seq - 1
                c.last_seq = seq
                h = handlers.get(cid)
                if h is not None:
                    h(log_ns, data[pos + 31 : end])
                count += 1
                last = log_ns
            else:
                self._schema_or_channel(op, data[pos + 9 : end], report)
            pos = end
        return pos, count, last

    def _run(
        self, data: bytes, pos: int, stride: int, report: ScanReport
    ) -> tuple[int, int, int | None]:
        """The run of message records of ``stride`` bytes each starting at ``pos``, dispatched
        at once: (records in the run, 0 when shorter than :data:`RUN_MIN`; messages; last log
        time).  Does what the record-by-record walk does, in the same order per channel.

        Why: the walk costs about 1.5 us per message in Python, the run about 0.05 us (an IMU
        MCAP of 200k messages: ``benchmarks/bench_import.py``).
        """
        kmax = (len(data) - pos) // stride

        def field(dtype: str, at: int, k: int) -> npt.NDArray[Any]:
            return np.ndarray((k,), dtype, data, pos + at, (stride,))

        good = (field("u1", 0, kmax) == OP_MESSAGE) & (field("<u8", 1, kmax) == stride - 9)
        k = kmax if good.all() else int(np.argmin(good))
        if k < RUN_MIN:
            return 0, 0, None
        cid, seq, log = field("<u2", 9, k), field("<u4", 11, k), field("<u8", 15, k)
        first = int(cid[0])
        any_bad = int(log.max()) > NS_MAX
        if not any_bad and cid.min() == cid.max():  # one channel, every time valid: as is
            self._dispatch(
                _Run(data, pos, stride, k, None), first, log.astype(np.int64), seq, report
            )
            return k, k, int(log[-1])
        bad = log > NS_MAX
        if any_bad:
            for c, m in zip(*np.unique(cid[bad], return_counts=True), strict=True):
                report.bad_time[int(c)] = report.bad_time.get(int(c), 0) + int(m)
        ok = ~bad
        ids, at = np.unique(cid, return_index=True)
        got = 0
        for c in ids[np.argsort(at)]:  # in order of first appearance, as the walk creates them
            sel = ok & (cid == c)
            ts = log[sel].astype(np.int64)
            if len(ts):
                got += len(ts)
                self._dispatch(_Run(data, pos, stride, k, sel), int(c), ts, seq[sel], report)
        return k, got, (int(log[ok][-1]) if got else None)

    def _dispatch(
        self,
        run: _Run,
        cid: int,
        log_ns: npt.NDArray[np.int64],
        seq: npt.NDArray[np.uint32],
        report: ScanReport,
    ) -> None:
        """One channel's messages of a run: counts, sequence gaps, then its handler."""
        c = report.channels.get(cid)
        if c is None:
            c = report.channels[cid] = ChannelCount(first_ns=int(log_ns[0]))
        c.messages += len(log_ns)
        c.last_ns = int(log_ns[-1])
        s = seq.astype(np.int64)
        s0 = int(s[0])
        if (np.diff(s) == 1).all():  # consecutive: a gap can only be before the first
            if s0 and c.last_seq and s0 > c.last_seq + 1:
                c.seq_gaps += s0 - c.last_seq - 1
        else:
            prev = np.empty_like(s)
            prev[0], prev[1:] = c.last_seq, s[:-1]
            gap = (s != 0) & (prev != 0) & (s > prev + 1)
            if gap.any():
                c.seq_gaps += int((s - prev - 1)[gap].sum())
        c.last_seq = int(s[-1])
        h = self.handlers.get(cid)
        if h is None:
            return
        block = getattr(h, "add_block", None)
        data, pos, stride, sel = run.data, run.pos, run.stride, run.sel
        if block is not None:  # payloads as a (messages, bytes) view of the chunk
            rows = np.ndarray((run.k, stride - 31), "u1", data, pos + 31, (stride, 1))
            block(log_ns, rows if sel is None else rows[sel])
            return
        starts = pos + stride * (np.arange(run.k) if sel is None else np.flatnonzero(sel))
        for t, at in zip(log_ns.tolist(), starts.tolist(), strict=True):
            h(t, data[at + 31 : at + stride])

    def _chunk(self, body: bytes, offset: int, report: ScanReport, complete: bool) -> None:
        """Decompress and dispatch one chunk record body (``complete`` False: a cut-off prefix)."""
        lost = LostChunk(offset, "the file ends inside this chunk")
        try:
            start_ns, end_ns, usize, crc, clen = struct.unpack_from("<QQQII", body, 0)
            lost.start_ns, lost.end_ns, lost.uncompressed_size = start_ns, end_ns, usize
            compression = body[32 : 32 + clen].decode()
            raw = body[32 + clen + 8 :]
            if complete:
                data = self._budget.inflate(compression, raw, usize)
                if crc and zlib.crc32(data) != crc:
                    lost.reason = "chunk CRC mismatch (damaged)"
                    report.lost.append(lost)
                    self._open = _Open(offset, 0, lost)
                    return
            else:
                data = self._budget.inflate(compression, raw, complete=False)
        except (struct.error, UnicodeDecodeError, InflateError) as err:
            if complete:
                lost.reason = f"chunk could not be decompressed: {err}"
                self._open = _Open(offset, 0, lost)
            report.lost.append(lost)
            return
        used, count, last = self._records(data, report)
        if not complete:
            lost.salvaged_messages, lost.salvaged_bytes, lost.last_salvaged_ns = count, used, last
            report.lost.append(lost)
        elif used < len(data):
            lost.reason = (
                f"a damaged record at byte {used} of its {len(data)} uncompressed bytes "
                "(a length past the chunk's end or an impossible opcode)"
            )
            lost.salvaged_messages, lost.salvaged_bytes, lost.last_salvaged_ns = count, used, last
            report.lost.append(lost)
            self._open = _Open(offset, count, lost, data=data, stop=used)
        else:
            report.chunks += 1
            report.chunk_record_bytes += used
            report.chunk_messages += count
            self._open = _Open(offset, count, None, start_ns=lost.start_ns, end_ns=lost.end_ns)

    def _message_index(self, body: bytes, report: ScanReport) -> None:
        """A message index (after its chunk): the chunk's declared count for one channel;
        messages past a damaged record are read at their indexed offsets."""
        if len(body) < 6:
            return
        cid, nbytes = struct.unpack_from("<HI", body, 0)
        n = min(nbytes, len(body) - 6) // 16
        report.indexed[cid] = report.indexed.get(cid, 0) + n
        op = self._open
        if op is None:
            return
        op.indexed += n
        op.has_index = True
        if op.data is None or op.lost is None:
            return
        data, lost = op.data, op.lost
        for k in range(n):
            log_ns, off = struct.unpack_from("<QQ", body, 6 + 16 * k)
            if off < op.stop:
                continue
            got = 0
            if off + 9 <= len(data) and data[off] == OP_MESSAGE:
                end = off + 9 + _LEN.unpack_from(data, off + 1)[0]
                if end <= len(data):
                    got = self._records(data[off:end], report)[1]
            lost.salvaged_messages += got
            if not got:
                lo, hi = lost.missing_ns or (log_ns, log_ns)
                lost.missing_ns = (min(lo, log_ns), max(hi, log_ns))

    def _close(self, report: ScanReport) -> None:
        """The chunk's message indexes are all seen: hold what was read against them."""
        op, self._open = self._open, None
        if op is None or not op.has_index:
            return
        if op.lost is not None:
            op.lost.indexed = op.indexed
            if op.data is not None and op.lost.salvaged_messages >= op.indexed:
                op.lost.reason += f"; all {op.indexed} messages recovered from its message index"
        elif op.read < op.indexed:
            report.lost.append(
                LostChunk(
                    op.offset,
                    f"{op.read} of the {op.indexed} messages its message index lists were read",
                    start_ns=op.start_ns,
                    end_ns=op.end_ns,
                    salvaged_messages=op.read,
                    indexed=op.indexed,
                )
            )

    def _top_level(self, op: int, head: bytes, body: bytes, report: ScanReport) -> None:
        """Dispatch one complete record outside a chunk."""
        if op in (OP_SCHEMA, OP_CHANNEL):
            self._schema_or_channel(op, body, report)
        elif op == OP_MESSAGE:
            self._records(head + body, report)
        elif op == OP_MESSAGE_INDEX:
            self._message_index(body, report)
        elif op == OP_STATISTICS:
            try:
                report.statistics = Statistics.read(_stream(body))
            except _RECORD_ERRORS:
                report.bad_records.append("the statistics record is damaged; ignored")
        elif op == OP_METADATA:
            try:
                md = Metadata.read(_stream(body))
            except _RECORD_ERRORS:
                report.bad_records.append("a damaged metadata record was skipped")
                return
            report.metadata[md.name] = dict(md.metadata)
            if self._on_metadata is not None:
                self._on_metadata(md)

    def run(
        self, fh: IO[bytes], size: int, resync: Mapping[int, tuple[int, int]] | None = None
    ) -> ScanReport:
        """Scan the whole stream (positioned at its start) of ``size`` bytes.

        ``resync``: chunk offset -> log time range, from an intact summary; a record whose
        length runs past the end of the file is then skipped to the next chunk instead of
        ending the scan (and, if it was a chunk, its time range is known).
        """
        starts = sorted(resync or {})
        report = ScanReport(size=size)
        self._budget = InflateBudget(size)
        if fh.read(8) != MAGIC:
            raise ValueError("not an MCAP file (bad magic)")
        pos = 8
        while True:
            head = fh.read(9)
            if len(head) < 9:
                report.truncated = len(head) > 0 or not report.footer
                break
            op = head[0]
            length = _LEN.unpack_from(head, 1)[0]
            nxt = next((r for r in starts if r > pos), None) if pos + 9 + length > size else None
            if nxt is not None:
                self._close(report)
                _skip(fh, nxt - pos - 9)
                self._advance(nxt - pos)
                report.lost.append(
                    LostChunk(
                        pos,
                        f"a record declaring {length} bytes, past the end of the file; "
                        f"read on from the next chunk the summary lists, at byte {nxt}",
                        *(resync or {}).get(pos, (None, None)),
                    )
                )
                pos = nxt
                continue
            body = fh.read(min(length, max(size - pos - 9, 0)))  # never more than the file
            self._advance(9 + len(body))
            if op != OP_MESSAGE_INDEX:
                self._close(report)
            if len(body) < length:
                report.truncated = True
                if op == OP_CHUNK:
                    self._chunk(body, pos, report, complete=False)
                break
            if op == OP_CHUNK:
                self._chunk(body, pos, report, complete=True)
            elif op == OP_FOOTER:
                report.footer = True
                pos += 9 + length
                break
            else:
                self._top_level(op, head, body, report)
            pos += 9 + length
        self._close(report)
        report.end_offset = pos
        return report


_FOOTER = 9 + 20 + 8


def _skip(fh: IO[bytes], n: int) -> None:
    """Read past ``n`` bytes of a forward-only stream, 1 MiB at a time."""
    while n > 0 and (b := fh.read(min(n, 1 << 20))):
        n -= len(b)


@dataclass
class Summary:
    """What an intact summary section says: the statistics and where every chunk starts."""

    statistics: Statistics | None = None
    chunks: dict[int, tuple[int, int]] = field(default_factory=dict)  # offset -> log times

    @property
    def chunk_starts(self) -> list[int]:
        """Chunk offsets, in order."""
        return sorted(self.chunks)


def read_summary(fh: IO[bytes], size: int) -> Summary:
    """The Statistics record and the chunk offsets of a file's summary, found from its
    footer (empty when the file has no summary, or a damaged one).

    Reads record headers of the summary section, and the bodies of those two kinds only
    (seeking past the rest), so it costs little and trusts no length beyond the file.
    """
    out = Summary()
    if size < 8 + _FOOTER:
        return out
    fh.seek(size - _FOOTER)
    tail = fh.read(_FOOTER)
    if len(tail) < _FOOTER or tail[0] != OP_FOOTER or tail[-8:] != MAGIC:
        return out
    pos = _LEN.unpack_from(tail, 9)[0]  # summary_start
    end = size - _FOOTER
    if not 8 <= pos < end:
        return out
    while pos + 9 <= end:
        fh.seek(pos)
        head = fh.read(9)
        length = _LEN.unpack_from(head, 1)[0]
        if pos + 9 + length > end:
            return Summary()
        if head[0] == OP_STATISTICS:
            try:
                out.statistics = Statistics.read(_stream(fh.read(length)))
            except _RECORD_ERRORS:
                return Summary()
        elif head[0] == OP_CHUNK_INDEX and length >= 24:
            t0, t1, start = struct.unpack("<QQQ", fh.read(24))
            if 8 <= start < size:
                out.chunks[start] = (t0, t1)
        pos += 9 + length
    return out
