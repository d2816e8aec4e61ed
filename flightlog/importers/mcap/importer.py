"""MCAP importer: ROS 2 CDR, ROS 1, protobuf (incl. Foxglove schemas) and JSON channels.

Decoders come from factories, tried in order, each of which may decline
(``mcap`` style): mcap-ros2-support for ``cdr``/``ros2msg``, rosbags' ROS 1
deserializer for ``ros1``/``ros1msg``, mcap-protobuf-support for
``protobuf``, and :func:`json.loads` for ``json`` (fields taken by their ROS
names; Foxglove's ``PoseInFrame`` and ``FrameTransform`` by their own).  A
channel no factory accepts is skipped with a warning.  Standard
``sensor_msgs/Imu`` and ``geometry_msgs/QuaternionStamped`` channels (schema
hash checked) are decoded in batches by :mod:`flightlog.importers.ros.fixedblock`.

Foxglove has no IMU schema; ``foxglove.PoseInFrame`` (``pose``) and
``foxglove.FrameTransform`` (``rotation``, ``translation``) give attitude, and
altitude from their z when named with ``--topic altitude=TOPIC``.

The file is read front to back by :class:`flightlog.importers.mcap.scan.McapScan`, so a
truncated or damaged file yields every intact chunk, plus one warning saying
how many messages and what time range were lost (exact when the file's
statistics or flightlog's own metadata record survive, an estimate from the
lost chunk's header otherwise).  ``metadata.extra["lost"]`` holds the numbers.
"""

from __future__ import annotations

import contextlib
import io
import json
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Metadata, Schema

from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions
from flightlog.importers.assemble import Plan, build_log, make_plan
from flightlog.importers.inventory import TopicStats, collect
from flightlog.importers.limits import InflateBudget, capacity_hint, embedded_roles
from flightlog.importers.mcap.loss import describe_loss
from flightlog.importers.mcap.scan import MAGIC, ChannelCount, Handler, McapScan, read_summary
from flightlog.importers.ros.decode import TRACE_PREFIX, kind_of, normalize_type, wrap_json
from flightlog.importers.ros.fixedblock import FastDecode, fast_decode, has_block
from flightlog.importers.ros.rosout import RosoutEvents, is_log
from flightlog.importers.ros.tf import StaticTransforms, is_tf_static
from flightlog.importers.streams import TopicSink, raw_handler
from flightlog.log import provenance
from flightlog.log.types import FlightLog
from flightlog.progress import progress

Decoder = Callable[[bytes], Any]


def ros_typename(name: str) -> str:
    """Any spelling -> rosbags' ``pkg/msg/Type``."""
    pkg, _, typ = normalize_type(name).rpartition("/")
    return f"{pkg}/msg/{typ}"


def _ros1_decoder(schema: Schema) -> tuple[Decoder, FastDecode | None]:
    """A rosbags ROS 1 decoder for ``schema``, and its batched decoding when the schema is
    a standard fixed-block one (MD5 checked)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    name = ros_typename(schema.name)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema.data.decode(), name))
    fast = fast_decode(name, store.generate_msgdef(name)[1]) if has_block(name) else None
    return (lambda data: store.deserialize_ros1(data, name)), fast


def _ros2_fast(schema: Schema) -> FastDecode | None:
    """The batched decoding of a standard fixed-block ROS 2 schema (RIHS01 checked)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    name = ros_typename(schema.name)
    if not has_block(name):
        return None
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema.data.decode(), name))
    return fast_decode(name, store.hash_rihs01(name))


def summary_counts(path: Path) -> tuple[dict[int, int], dict[int, tuple[int, int]]]:
    """Per-channel preallocation hints from an intact file's statistics, and the offsets
    of its chunks (for the scan to resynchronise on); empty without a summary.

    The counts the file declares are bounded by its real size
    (:func:`flightlog.importers.limits.capacity_hint`): a damaged count of 2**40 preallocates
    nothing
    unusual.
    """
    try:
        with path.open("rb") as fh:
            size = fh.seek(0, 2)
            summary = read_summary(fh, size)
    except OSError:
        return {}, {}
    stats = summary.statistics
    counts = dict(stats.channel_message_counts) if stats is not None else {}
    hints = {cid: capacity_hint(n, size) for cid, n in counts.items()}
    return {cid: n for cid, n in hints.items() if n is not None}, summary.chunks


def decoder_for(encoding: str, schema: Schema | None) -> tuple[Decoder, FastDecode | None] | None:
    """The first factory accepting ``(encoding, schema)``: (decoder, batched decoding or None)."""
    if schema is None:
        return None
    if encoding == "cdr" and schema.encoding == "ros2msg":
        from mcap_ros2.decoder import DecoderFactory as Ros2Factory

        dec = Ros2Factory().decoder_for(encoding, schema)
        return (dec, _ros2_fast(schema)) if dec else None
    if encoding == "ros1" and schema.encoding == "ros1msg":
        return _ros1_decoder(schema)
    if encoding == "protobuf" and schema.encoding == "protobuf":
        from mcap_protobuf.decoder import DecoderFactory as ProtoFactory

        decp = ProtoFactory().decoder_for(encoding, schema)
        return (decp, None) if decp else None
    if encoding == "json":
        return (lambda data: wrap_json(json.loads(data))), None
    return None


class _Reader:
    """Channel -> sink wiring for one import."""

    def __init__(self, path: Path, plan: Plan, zstd_messages: bool = False) -> None:
        self.path = path
        self.plan = plan
        self.zstd_messages = zstd_messages
        self.budget = InflateBudget(path.stat().st_size if zstd_messages else 0)
        self.sinks: dict[str, TopicSink] = {}
        self.types: dict[str, str] = {}
        self.warnings: list[str] = []
        self.expected: dict[int, int] = {}
        self.statics = StaticTransforms()
        self.rosout = RosoutEvents()
        self.provenance: dict[str, Any] | None = None

    def on_metadata(self, md: Metadata) -> None:
        """flightlog's writer records its role -> topic map (the default choice of topics)
        and, for a simulated log, its provenance."""
        if md.name == "flightlog" and provenance.KEY in md.metadata:
            self.provenance = provenance.decode(md.metadata[provenance.KEY])
        if md.name == "flightlog" and "roles" in md.metadata:
            where = "the flightlog metadata record"
            self.plan.embedded.update(embedded_roles(md.metadata["roles"], where, self.warnings))

    def on_channel(self, ch: Channel, schema: Schema | None) -> Handler | None:
        """Decide how (and whether) to decode a channel."""
        msgtype = schema.name if schema is not None else ch.metadata.get("type", "")
        self.types.setdefault(ch.topic, msgtype)
        if ch.topic.startswith(TRACE_PREFIX):  # a Trace beside its log: not a stream
            return None
        if is_tf_static(ch.topic, msgtype) or is_log(msgtype):
            try:
                dec = decoder_for(ch.message_encoding, schema)
            except (McapError, ValueError, KeyError, TypeError, AttributeError):
                dec = None
            if dec is None:
                return None
            if is_log(msgtype):
                return self.rosout.handler(ch.topic, dec[0])
            return self.statics.handler(dec[0])
        kind = kind_of(msgtype)
        if kind is None or not self.plan.wants(ch.topic, msgtype) or ch.topic in self.sinks:
            return None
        try:
            with contextlib.redirect_stderr(io.StringIO()):  # the ROS 2 parser prints, too
                found = decoder_for(ch.message_encoding, schema)
        except Exception as err:  # whatever a garbled definition makes a parser raise
            self.warnings.append(
                f"{ch.topic}: schema {msgtype!r} could not be parsed "
                f"({type(err).__name__}: {err}); skipped"
            )
            return None
        if found is None:
            self.warnings.append(
                f"{ch.topic}: message encoding {ch.message_encoding!r} with schema encoding "
                f"{schema.encoding if schema else 'none'!r} is not supported; skipped"
            )
            return None
        decode, fast = found
        if self.zstd_messages:  # rosbag2 "message" compression: each payload is a zstd frame
            budget, inner = self.budget, decode
            decode, fast = (lambda data: inner(budget.inflate("zstd", data))), None
        sink = TopicSink(ch.topic, msgtype, kind, self.plan.joy, self.expected.get(ch.id))
        self.sinks[ch.topic] = sink
        return raw_handler(sink, decode, fast)


class McapImporter:
    """MCAP files (any profile); see the module docstring."""

    name = "mcap"

    def sniff(self, path: Path) -> bool:
        """A file starting with the MCAP magic ``\\x89MCAP0\\r\\n``."""
        if not path.is_file():
            return False
        with path.open("rb") as fh:
            return fh.read(8) == MAGIC

    def read(
        self,
        path: Path,
        options: ImportOptions,
        zstd_messages: bool = False,
        embedded: dict[str, str] | None = None,
    ) -> FlightLog:
        """Read every decodable channel, recovering what is intact in a damaged file.

        ``zstd_messages``: every payload is zstd-compressed (the storage file of a ROS 2
        bag written with message compression, read without rosbags).  ``embedded``: a
        writer's role -> topic map found outside the file (a ROS 2 bag's ``custom_data``).
        """
        plan = make_plan(path, options)
        plan.embedded.update(embedded or {})
        reader = _Reader(path, plan, zstd_messages)
        reader.expected, chunks = summary_counts(path)
        size = path.stat().st_size
        try:
            with (
                path.open("rb") as fh,
                progress(f"reading {path.name}", size, options.progress, unit="B") as bar,
            ):
                scan = McapScan(reader.on_channel, reader.on_metadata, bar.advance)
                report = scan.run(fh, size, chunks)
        except OSError as err:
            raise LogFormatError(path, f"cannot read: {err.strerror or err}") from err
        except (McapError, ValueError, struct.error, UnicodeDecodeError) as err:
            raise LogFormatError(path, f"damaged MCAP record: {err}") from err
        for sink in reader.sinks.values():
            sink.finish()
        if not scan.channels and (report.truncated or not report.footer):
            raise LogFormatError(
                path, f"truncated MCAP: the file ends at byte {size} before any channel or message"
            )
        inventory = collect(
            TopicStats(ch.topic, reader.types.get(ch.topic, ""), c.messages, c.first_ns, c.last_ns)
            for cid, ch in scan.channels.items()
            for c in [report.channels.get(cid) or ChannelCount()]
        )
        log = build_log(
            path, "mcap", reader.sinks, reader.types, plan, inventory, reader.statics, reader.rosout
        )
        log.metadata.warnings.extend(reader.warnings)
        loss = describe_loss(report, scan.channels, log.metadata.start_ns)
        if loss is not None:
            text, numbers = loss
            log.metadata.warnings.insert(0, text)
            log.metadata.extra["lost"] = numbers
        if reader.provenance is not None:
            log.metadata.extra[provenance.KEY] = reader.provenance
        log.metadata.extra["mcap"] = {
            "chunks": report.chunks,
            "messages": report.messages,
            "footer": report.footer,
        }
        return log


IMPORTER = McapImporter()
