"""ROS 1 ``.bag`` files and ROS 2 bag directories (sqlite3 and mcap storage), via rosbags.

``rosbags.highlevel.AnyReader`` reads both.  Bags that embed their message
definitions (every ROS 1 bag, ROS 2 bags from Iron on) need no typestore;
older ROS 2 bags without definitions are read with the Humble typestore.
Standard ``sensor_msgs/Imu`` and ``geometry_msgs/QuaternionStamped``
connections (checked by the connection's MD5 / RIHS01 hash) are decoded in
batches by :mod:`._fixedblock`; everything else is deserialized by rosbags and
shares the extractors of :mod:`._ros` with MCAP.

A ROS 1 bag rosbags cannot read (its index missing after a truncated
recording, a damaged chunk, ...) is read by :mod:`._bag1_salvage` instead: its
chunks front to back, every intact one kept, with a warning saying what was
lost.  What was read is held against the counts the bag declares (the ROS 1
index, ROS 2 ``metadata.yaml``); a topic short of them is a warning with the
numbers.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from flightlog.errors import FlightlogError, LogFormatError
from flightlog.importers import ImportOptions
from flightlog.importers._assemble import Plan, build_log, make_plan
from flightlog.importers._fixedblock import FastDecode, fast_decode, has_block
from flightlog.importers._limits import capacity_hint, embedded_roles, shortfall
from flightlog.importers._ros import kind_of
from flightlog.importers._streams import TopicSink, raw_handler
from flightlog.progress import progress
from flightlog.types import FlightLog

BAG1_MAGIC = b"#ROSBAG V2.0\n"
ROS_TYPE = re.compile(r"[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)+")
"""``pkg/Type`` or ``pkg/msg/Type``: anything else in a bag's connection is damage."""
STORAGE_SUFFIXES = (".db3", ".mcap")


class Wiring:
    """Topic -> sink handlers for one bag import (shared with the salvage reader)."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.sinks: dict[str, TopicSink] = {}
        self.types: dict[str, str] = {}

    def connect(
        self,
        topic: str,
        msgtype: str,
        decode: Callable[[bytes], Any],
        fast: FastDecode | None,
        expected: int | None = None,
    ) -> Callable[[int, bytes], None] | None:
        """The handler for a connection's raw messages, None to skip the connection."""
        self.types.setdefault(topic, msgtype)
        kind = kind_of(msgtype)
        if kind is None or not self.plan.wants(topic, msgtype):
            return None
        sink = self.sinks.get(topic)
        if sink is None:
            sink = self.sinks[topic] = TopicSink(topic, msgtype, kind, self.plan.joy, expected)
        elif sink.batcher is not None:
            return sink.batcher.add
        return raw_handler(sink, decode, fast)

    def finish(self) -> None:
        """Flush the batched decoders."""
        for sink in self.sinks.values():
            sink.finish()


def _read_any(path: Path, fmt: str, plan: Plan, show: bool) -> FlightLog:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    default = get_typestore(Stores.ROS2_HUMBLE) if fmt == "ros2bag" else None
    wiring = Wiring(plan)
    size = _bag_bytes(path)
    warnings: list[str] = []
    with AnyReader([path], default_typestore=default) as reader:
        for r in reader.readers:
            meta = getattr(r, "metadata", None) or getattr(
                getattr(r, "storage", None), "metadata", None
            )
            custom = getattr(meta, "custom", None) or {}  # rosbags >= 0.10 keeps it in .storage
            if "flightlog.roles" in custom:
                where = "the bag's custom metadata"
                plan.embedded.update(embedded_roles(custom["flightlog.roles"], where, warnings))
        handlers: dict[int, Callable[[int, bytes], None]] = {}
        for c in reader.connections:
            if not ROS_TYPE.fullmatch(c.msgtype):
                warnings.append(
                    f"{c.topic}: message type {c.msgtype!r} is not a ROS type name (damaged); "
                    "the topic was skipped"
                )
                continue
            h = wiring.connect(
                c.topic,
                c.msgtype,
                _deserializer(reader, c.msgtype),
                _fast(reader, c, fmt),
                capacity_hint(c.msgcount, size),
            )
            if h is not None:
                handlers[c.id] = h
        wanted = [c for c in reader.connections if c.id in handlers]
        total = sum(c.msgcount for c in wanted)
        with progress(f"reading {path.name}", total, show, unit="msgs") as bar:
            read = _pump(reader.messages(connections=wanted), handlers, bar.advance)
        wiring.finish()
        declared = _declared(wanted)
    log = build_log(path, fmt, wiring.sinks, wiring.types, plan)
    log.metadata.warnings.extend(warnings)
    got: dict[str, int] = {}
    for c in wanted:
        got[c.topic] = got.get(c.topic, 0) + read.get(c.id, 0)
    source = "the bag index" if fmt == "ros1bag" else "metadata.yaml"
    short = shortfall(got, declared, source, size)
    if short is not None:
        log.metadata.warnings.insert(0, short.text())
        log.metadata.extra["lost"] = short.numbers()
    return log


def _bag_bytes(path: Path) -> int:
    """Bytes on disk of a bag file or of a ROS 2 bag directory's files."""
    if path.is_file():
        return path.stat().st_size
    return sum(p.stat().st_size for p in path.iterdir() if p.is_file())


def _declared(connections: Iterable[Any]) -> dict[str, int]:
    """Per-topic message counts the bag declares (its index, or ``metadata.yaml``)."""
    out: dict[str, int] = {}
    for c in connections:
        if isinstance(c.msgcount, int) and c.msgcount > 0:
            out[c.topic] = out.get(c.topic, 0) + c.msgcount
    return out


def _fast(reader: Any, conn: Any, fmt: str) -> FastDecode | None:
    """Batched decoding for a standard fixed-block connection: ROS 2 by the RIHS01 of the
    reader's definition, ROS 1 by the connection's MD5."""
    if not has_block(conn.msgtype):
        return None
    if fmt == "ros2bag":
        return fast_decode(conn.msgtype, reader.typestore.hash_rihs01(conn.msgtype))
    return fast_decode(conn.msgtype, conn.digest)


def _deserializer(reader: Any, msgtype: str) -> Callable[[bytes], Any]:
    return lambda data: reader.deserialize(data, msgtype)


def _pump(
    messages: Iterable[tuple[Any, int, bytes]],
    handlers: dict[int, Callable[[int, bytes], None]],
    advance: Callable[[float], None],
) -> dict[int, int]:
    """The hot loop: raw messages to their handlers (progress every 4096 messages);
    returns the messages read per connection id."""
    n = 0
    read = dict.fromkeys(handlers, 0)
    for conn, t, raw in messages:
        handlers[conn.id](t, raw)
        read[conn.id] += 1
        n += 1
        if n & 4095 == 0:
            advance(4096)
    advance(n & 4095)
    return read


class RosbagImporter:
    """ROS 1 (``version=1``) or ROS 2 (``version=2``) bags."""

    def __init__(self, version: int) -> None:
        self.version = version
        self.name = "ros1bag" if version == 1 else "ros2bag"

    def sniff(self, path: Path) -> bool:
        """ROS 1: a file starting ``#ROSBAG V2.0``.  ROS 2: a directory with a
        ``metadata.yaml`` or ``.db3``/``.mcap`` storage files (a missing
        ``metadata.yaml`` is then reported by :meth:`read`), or its ``metadata.yaml``.
        """
        if self.version == 1:
            if not path.is_file():
                return False
            with path.open("rb") as fh:
                return fh.read(len(BAG1_MAGIC)) == BAG1_MAGIC
        if path.is_file():
            return path.name == "metadata.yaml"
        return path.is_dir() and (
            (path / "metadata.yaml").is_file()
            or any(p.suffix in STORAGE_SUFFIXES for p in path.iterdir() if p.is_file())
        )

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read the bag; translate every rosbags error at this boundary."""
        plan = make_plan(path, options)
        bag = path.parent if path.is_file() and self.version == 2 else path
        if self.version == 2 and not (bag / "metadata.yaml").is_file():
            files = sorted(p.name for p in bag.iterdir() if p.suffix in STORAGE_SUFFIXES)
            raise LogFormatError(
                bag,
                f"looks like a ROS 2 bag ({', '.join(files) or 'no storage files'}) but has no "
                "metadata.yaml (regenerate it with 'ros2 bag reindex')",
            )
        try:
            return _read_any(bag, self.name, plan, options.progress)
        except FlightlogError:
            raise
        except Exception as err:  # whatever rosbags (or what it wraps) raises on a damaged bag
            if isinstance(err, OSError) and err.errno is not None:  # not bz2's "Invalid data"
                raise LogFormatError(bag, f"cannot read: {err.strerror or err}") from err
            reason = _reason(err)
            if self.version == 1:
                from flightlog.importers._bag1_salvage import salvage

                return salvage(bag, plan, options.progress, reason)
            mcaps = sorted(bag.glob("*.mcap"))
            if len(mcaps) == 1:
                return _recover_mcap_storage(bag, mcaps[0], options, reason)
            raise LogFormatError(bag, f"unreadable ROS 2 bag: {reason}") from err


def _reason(err: BaseException) -> str:
    """A readable reason from an exception whose message may be empty or just a key."""
    text = " ".join(str(a) for a in err.args).strip()
    if isinstance(err, KeyError) or not text:
        return f"{type(err).__name__} {text}".strip()
    return text


def _recover_mcap_storage(bag: Path, storage: Path, options: ImportOptions, why: str) -> FlightLog:
    """A ROS 2 bag in mcap storage that rosbags cannot open (e.g. truncated): the recovering
    MCAP reader takes its one storage file, and the log says so."""
    from flightlog.importers.mcap import IMPORTER as MCAP

    meta = bag / "metadata.yaml"
    text = meta.read_text(errors="replace") if meta.is_file() else ""
    zstd = "compression_mode: message" in text.lower() and "zstd" in text.lower()
    log = MCAP.read(storage, options, zstd_messages=zstd)
    log.metadata.source, log.metadata.format = str(bag), "ros2bag"
    log.metadata.warnings.insert(
        0, f"rosbags could not open the bag ({why}); {storage.name} was read directly instead"
    )
    return log


ROS1_IMPORTER = RosbagImporter(1)
ROS2_IMPORTER = RosbagImporter(2)
