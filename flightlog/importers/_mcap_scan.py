"""A forward, recovering scan of an MCAP file's records (no seeking, no summary needed).

The stock readers either need the summary at the end of the file (the seeking
reader) or stop with an exception at the first damaged record.  This scan reads
records front to back, decodes messages inside each chunk with a tight
``struct`` loop (the per-message hot path), and when the file stops making
sense -- truncated mid-record, a chunk failing its CRC or decompression -- it
keeps everything intact before (and, for damaged chunks, after) and records
what was lost in a :class:`ScanReport`: the byte offset, the lost chunk's log
time range and size from its header, and messages salvaged from an
uncompressed partial chunk.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import IO

from mcap.data_stream import ReadDataStream
from mcap.records import Channel, Metadata, Schema, Statistics

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = (
    0x01,
    0x02,
    0x03,
    0x04,
    0x05,
    0x06,
)
OP_STATISTICS, OP_METADATA, OP_DATA_END = 0x0B, 0x0C, 0x0F
_MSG = struct.Struct("<HIQ")  # channel_id, sequence, log_time (publish_time follows)
_LEN = struct.Struct("<Q")

Handler = Callable[[int, bytes], None]
"""Receives ``(log_time_ns, payload)`` of one message on a channel."""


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

    @property
    def messages(self) -> int:
        """Messages read (all channels)."""
        return sum(c.messages for c in self.channels.values())


def _stream(data: bytes) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(data))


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

    # ---- records --------------------------------------------------------------

    def _schema_or_channel(self, op: int, body: bytes) -> None:
        if op == OP_SCHEMA:
            s = Schema.read(_stream(body))
            self.schemas[s.id] = s
        else:
            ch = Channel.read(_stream(body))
            if ch.id not in self.channels:
                self.channels[ch.id] = ch
                schema = self.schemas.get(ch.schema_id) if ch.schema_id else None
                self.handlers[ch.id] = self._on_channel(ch, schema)

    def _records(self, data: bytes, report: ScanReport) -> tuple[int, int, int | None]:
        """Dispatch the records in ``data`` (chunk content): (bytes, messages, last log time)."""
        pos, n, count, last = 0, len(data), 0, None
        handlers, counts = self.handlers, report.channels
        unpack_len, unpack_msg = _LEN.unpack_from, _MSG.unpack_from
        while pos + 9 <= n:
            op = data[pos]
            end = pos + 9 + unpack_len(data, pos + 1)[0]
            if end > n:
                break
            if op == OP_MESSAGE:
                cid, seq, log_ns = unpack_msg(data, pos + 9)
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
            elif op in (OP_SCHEMA, OP_CHANNEL):
                self._schema_or_channel(op, data[pos + 9 : end])
            pos = end
        return pos, count, last

    def _chunk(self, body: bytes, offset: int, report: ScanReport, complete: bool) -> None:
        """Decompress and dispatch one chunk record body (``complete`` False: a cut-off prefix)."""
        lost = LostChunk(offset, "the file ends inside this chunk")
        try:
            start_ns, end_ns, usize, crc, clen = struct.unpack_from("<QQQII", body, 0)
            lost.start_ns, lost.end_ns, lost.uncompressed_size = start_ns, end_ns, usize
            compression = body[32 : 32 + clen].decode()
            raw = body[32 + clen + 8 :]
            if complete:
                data = _decompress(compression, raw, usize)
                if crc and zlib.crc32(data) != crc:
                    lost.reason = "chunk CRC mismatch (damaged)"
                    report.lost.append(lost)
                    return
            else:
                data = _decompress_prefix(compression, raw)
        except (struct.error, UnicodeDecodeError, ValueError, RuntimeError) as err:
            if complete:
                lost.reason = f"chunk could not be decompressed ({err})"
            report.lost.append(lost)
            return
        used, count, last = self._records(data, report)
        if complete:
            report.chunks += 1
            report.chunk_record_bytes += used
            report.chunk_messages += count
        else:
            lost.salvaged_messages, lost.salvaged_bytes, lost.last_salvaged_ns = count, used, last
            report.lost.append(lost)

    def run(self, fh: IO[bytes], size: int) -> ScanReport:
        """Scan the whole stream (positioned at its start)."""
        report = ScanReport(size=size)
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
            body = fh.read(min(length, max(size - pos - 9, 0)))
            self._advance(9 + len(body))
            if len(body) < length:
                report.truncated = True
                if op == OP_CHUNK:
                    self._chunk(body, pos, report, complete=False)
                break
            if op == OP_CHUNK:
                self._chunk(body, pos, report, complete=True)
            elif op in (OP_SCHEMA, OP_CHANNEL):
                self._schema_or_channel(op, body)
            elif op == OP_MESSAGE:
                self._records(head + body, report)
            elif op == OP_STATISTICS:
                report.statistics = Statistics.read(_stream(body))
            elif op == OP_METADATA:
                md = Metadata.read(_stream(body))
                report.metadata[md.name] = dict(md.metadata)
                if self._on_metadata is not None:
                    self._on_metadata(md)
            elif op == OP_FOOTER:
                report.footer = True
                pos += 9 + length
                break
            pos += 9 + length
        report.end_offset = pos
        return report


def _decompress(compression: str, raw: bytes, size: int) -> bytes:
    if compression == "":
        return raw
    if compression == "zstd":
        import zstandard

        try:
            return zstandard.ZstdDecompressor().decompress(raw, max_output_size=size)
        except zstandard.ZstdError as err:
            raise ValueError(str(err)) from err
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        return bytes(lz4.frame.decompress(raw))
    raise ValueError(f"unsupported chunk compression {compression!r}")


def _decompress_prefix(compression: str, raw: bytes) -> bytes:
    """As much of a cut-off compressed stream as can be decoded (complete blocks only)."""
    if compression == "":
        return raw
    if compression == "zstd":
        import zstandard

        try:
            return bytes(zstandard.ZstdDecompressor().decompressobj().decompress(raw))
        except zstandard.ZstdError:
            return b""
    if compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        try:
            return bytes(lz4.frame.LZ4FrameDecompressor().decompress(raw))
        except RuntimeError:
            return b""
    return b""
