"""ROS 1 ``.bag`` files and ROS 2 bag directories (sqlite3 and mcap storage), via rosbags.

``rosbags.highlevel.AnyReader`` reads both.  Bags that embed their message
definitions (every ROS 1 bag, ROS 2 bags from Iron on) need no typestore;
older ROS 2 bags without definitions are read with the Humble typestore.
Standard ``sensor_msgs/Imu`` and ``geometry_msgs/QuaternionStamped``
connections (checked by the connection's MD5 / RIHS01 hash) are decoded in
batches by :mod:`.fixedblock`; everything else is deserialized by rosbags and shares the
extractors of :mod:`.decode` with MCAP.  From an uncompressed ROS 2 sqlite3 bag the messages
are fetched in batches straight from the storage (:func:`.ros2_storage.sqlite_batches`, the
rows and order rosbags yields).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flightlog.errors import FlightlogError, LogFormatError
from flightlog.importers import ImportOptions
from flightlog.importers.assemble import Plan, build_log, make_plan
from flightlog.importers.inventory import TopicStats, collect
from flightlog.importers.limits import capacity_hint, embedded_roles, shortfall
from flightlog.importers.ros.fixedblock import FastDecode, fast_decode, has_block
from flightlog.importers.ros.ros2_sqlite import SqliteBag, StorageDamaged, open_sqlite_bag
from flightlog.importers.ros.ros2_storage import (
    Batch,
    OutOfOrder,
    parse_metadata,
    readable_bag,
    sqlite_batches,
    sqlite_topics,
)
from flightlog.importers.ros.rosout import is_log
from flightlog.importers.ros.tf import is_tf_static
from flightlog.importers.ros.wiring import BAG1_MAGIC, Wiring
from flightlog.log import provenance
from flightlog.log.types import FlightLog
from flightlog.progress import progress

ROS_TYPE = re.compile(r"[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)+")
"""``pkg/Type`` or ``pkg/msg/Type``: anything else in a bag's connection is damage."""
STORAGE_SUFFIXES = (".db3", ".mcap")
PROVENANCE_KEY = "flightlog.provenance"
"""A ROS 2 bag's ``custom_data`` key of a simulated log's provenance."""


def _read_any(path: Path, fmt: str, plan: Plan, show: bool, source: Path) -> FlightLog:
    """Read ``path`` with rosbags (``source`` is what the user named, for messages); a plain
    ROS 2 sqlite3 bag opened without rosbags' reader (:mod:`.ros2_sqlite`), unless its
    storage fails while read: then rosbags' reader reads it and reports the damage."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if fmt == "ros2bag":
        direct = open_sqlite_bag(path, Stores.ROS2_HUMBLE)
        if direct is not None:
            try:
                with direct:
                    try:
                        return _read_open(direct, path, fmt, plan, show, source, by_rowid=True)
                    except OutOfOrder:  # a topic's times go back: read it by timestamp
                        return _read_open(direct, path, fmt, plan, show, source)
            except StorageDamaged:
                pass
    default = get_typestore(Stores.ROS2_HUMBLE) if fmt == "ros2bag" else None
    with AnyReader([path], default_typestore=default) as reader:
        return _read_open(reader, path, fmt, plan, show, source)


def _read_open(
    reader: Any, path: Path, fmt: str, plan: Plan, show: bool, source: Path, by_rowid: bool = False
) -> FlightLog:
    """:func:`_read_any` with the bag open (``reader``: an ``AnyReader`` or a
    :class:`.ros2_sqlite.SqliteBag`; ``by_rowid``: its table scanned in rowid order when
    every topic read has one connection and its own sink, see
    :func:`.ros2_storage.storage_batches`)."""
    wiring = Wiring(plan)
    size = _bag_bytes(path)
    warnings: list[str] = []
    custom = _custom_data(path) if fmt == "ros2bag" else {}
    if "flightlog.roles" in custom:
        where = "the bag's custom metadata"
        plan.embedded.update(embedded_roles(custom["flightlog.roles"], where, warnings))
    prov = provenance.decode(custom[PROVENANCE_KEY]) if PROVENANCE_KEY in custom else None
    if fmt == "ros1bag":
        prov = _ros1_provenance(reader)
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
    read: dict[int, int] = {}
    if wanted:  # connections=[] would mean "no filter": every message of the bag
        if isinstance(reader, SqliteBag):
            independent = len({c.topic for c in wanted}) == len(wanted) and not any(
                is_tf_static(c.topic, c.msgtype) or is_log(c.msgtype) for c in wanted
            )
            batches: Iterable[Batch] | None = reader.batches(wanted, by_rowid and independent)
        else:
            batches = sqlite_batches(reader, wanted) if fmt == "ros2bag" else None
        with progress(f"reading {source.name}", total, show, unit="msgs") as bar:
            if batches is not None:
                read = _pump_batches(batches, handlers, bar.advance)
            else:
                read = _pump(reader.messages(connections=wanted), handlers, bar.advance)
    wiring.finish()
    inventory = _inventory(reader, path, set(handlers))
    declared = _declared(wanted)
    log = build_log(
        source, fmt, wiring.sinks, wiring.types, plan, inventory, wiring.statics, wiring.rosout
    )
    log.metadata.warnings.extend(warnings)
    got: dict[str, int] = {}
    for c in wanted:
        got[c.topic] = got.get(c.topic, 0) + read.get(c.id, 0)
    origin = "the bag index" if fmt == "ros1bag" else "metadata.yaml"
    short = shortfall(got, declared, origin, size)
    if short is not None:
        log.metadata.warnings.insert(0, short.text())
        log.metadata.extra["lost"] = short.numbers()
    if prov is not None:
        log.metadata.extra[provenance.KEY] = prov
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


def _inventory(reader: Any, path: Path, read: set[int]) -> dict[str, TopicStats]:
    """Per-topic counts (rosbags: the ROS 1 index, ``metadata.yaml``) and, where the index
    has them cheaply, first/last times (ROS 1 index entries; the sqlite3 table, queried
    only when some connection was not read: the others' times come from their rows)."""
    stats = []
    for c in reader.connections:
        first = last = None
        for r in reader.readers:
            entries = (getattr(r, "indexes", None) or {}).get(c.id)  # ROS 1 only
            if entries:
                first, last = int(entries[0].time), int(entries[-1].time)
        stats.append(TopicStats(c.topic, c.msgtype, int(c.msgcount), first, last))
    table = collect(stats)
    if path.is_dir() and any(c.id not in read for c in reader.connections):
        for topic, s in sqlite_topics(path).items():
            if topic in table:
                table[topic].first_ns, table[topic].last_ns = s.first_ns, s.last_ns
    return table


def _custom_data(bag: Path) -> dict[str, str]:
    """A ROS 2 bag's ``metadata.yaml`` ``custom_data`` (rosbags' reader does not expose it)."""
    from ruamel.yaml.error import YAMLError

    try:
        info = parse_metadata((bag / "metadata.yaml").read_text(errors="replace"))
        custom = info["rosbag2_bagfile_information"].get("custom_data") or {}
    except (OSError, YAMLError, KeyError, TypeError, AttributeError):
        return {}
    return {str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {}


def _ros1_provenance(reader: Any) -> dict[str, Any] | None:
    """The provenance message a flightlog ROS 1 bag carries (:data:`provenance.ROS_TOPIC`)."""
    conns = [c for c in reader.connections if c.topic == provenance.ROS_TOPIC]
    if not conns:  # (an empty list would mean every connection to rosbags)
        return None
    for conn, _, raw in reader.messages(connections=conns):
        return provenance.decode(reader.deserialize(raw, conn.msgtype).data)
    return None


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
    calls = {cid: getattr(h, "add", h) for cid, h in handlers.items()}  # a batcher's bound add
    for conn, t, raw in messages:
        calls[conn.id](t, raw)
        read[conn.id] += 1
        n += 1
        if n & 4095 == 0:
            advance(4096)
    advance(n & 4095)
    return read


def _pump_batches(
    batches: Iterable[Batch],
    handlers: dict[int, Callable[[int, bytes], None]],
    advance: Callable[[float], None],
) -> dict[int, int]:
    """:func:`_pump` for batches of one connection's messages: a batch of equal-length
    payloads goes to a batched decoder as one ``(k, length)`` matrix."""
    read = dict.fromkeys(handlers, 0)
    for conn, times, data in batches:
        h, k = handlers[conn.id], len(times)
        block = getattr(h, "add_block", None)
        lengths = np.fromiter(map(len, data), np.int64, k) if block is not None else None
        if block is not None and lengths is not None and lengths.min() == lengths.max():
            rows = np.frombuffer(b"".join(data), np.uint8).reshape(k, int(lengths[0]))
            block(np.array(times, np.int64), rows)
        else:
            for t, d in zip(times, data, strict=True):
                h(t, d)
        read[conn.id] += k
        advance(k)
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
            return path.name == "metadata.yaml" or (path.suffix == ".db3" and _is_sqlite(path))
        return path.is_dir() and (
            (path / "metadata.yaml").is_file()
            or any(p.suffix in STORAGE_SUFFIXES for p in path.iterdir() if p.is_file())
        )

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read the bag; translate every rosbags error at this boundary."""
        plan = make_plan(path, options)
        bag = path.parent if path.is_file() and self.version == 2 else path
        storage = path if path.is_file() and path.suffix == ".db3" else None
        if self.version == 2 and not (bag / "metadata.yaml").is_file():
            files = sorted(p.name for p in bag.iterdir() if p.suffix in STORAGE_SUFFIXES)
            if storage is None and not any(f.endswith(".db3") for f in files):
                raise LogFormatError(
                    bag,
                    f"looks like a ROS 2 bag ({', '.join(files) or 'no storage files'}) but has "
                    "no metadata.yaml (regenerate it with 'ros2 bag reindex')",
                )
        try:
            if self.version == 1:
                return _read_any(bag, self.name, plan, options.progress, bag)
            fast = mcap_storage(bag) if storage is None else None
            if fast is not None:
                return _read_mcap_storage(bag, fast, options)
            with readable_bag(bag, storage) as (readable, note):
                log = _read_any(readable, self.name, plan, options.progress, bag)
            if note:
                log.metadata.warnings.insert(0, note)
            return log
        except FlightlogError:
            raise
        except Exception as err:  # whatever rosbags (or what it wraps) raises on a damaged bag
            if isinstance(err, OSError) and err.errno is not None:  # not bz2's "Invalid data"
                raise LogFormatError(bag, f"cannot read: {err.strerror or err}") from err
            reason = _reason(err)
            if self.version == 1:
                from flightlog.importers.ros.bag1_salvage import salvage

                return salvage(bag, plan, options.progress, reason)
            mcaps = sorted(bag.glob("*.mcap"))
            if len(mcaps) == 1:
                return _recover_mcap_storage(bag, mcaps[0], options, reason)
            raise LogFormatError(bag, f"unreadable ROS 2 bag: {reason}") from err


def _is_sqlite(path: Path) -> bool:
    """A file that starts with sqlite3's header (a ROS 2 storage file, with or without its
    ``metadata.yaml``; :meth:`RosbagImporter.read` reads its own tables when it is missing)."""
    with path.open("rb") as fh:
        return fh.read(16) == b"SQLite format 3\x00"


def _reason(err: BaseException) -> str:
    """A readable reason from an exception whose message may be empty or just a key."""
    text = " ".join(str(a) for a in err.args).strip()
    if isinstance(err, KeyError) or not text:
        return f"{type(err).__name__} {text}".strip()
    return text


@dataclass(frozen=True)
class McapStorage:
    """A ROS 2 bag whose one storage file is MCAP, as its ``metadata.yaml`` declares it."""

    file: Path
    zstd_messages: bool
    """rosbag2 "message" compression (each payload a zstd frame)."""
    declared: dict[str, int]
    """topic -> ``message_count`` of ``topics_with_message_count``."""


def mcap_storage(bag: Path) -> McapStorage | None:
    """The fast path's plan for ``bag``: one ``.mcap`` storage file of CDR messages,
    uncompressed or message-compressed with zstd; None for anything else (sqlite3, split
    bags, file compression, another serialization), which rosbags reads."""
    from ruamel.yaml.error import YAMLError

    try:
        info = parse_metadata((bag / "metadata.yaml").read_text(errors="replace"))
        info = info["rosbag2_bagfile_information"]
        files = [str(f) for f in info.get("relative_file_paths") or []]
        mode = str(info.get("compression_mode") or "").strip().lower()
        fmt = str(info.get("compression_format") or "").strip().lower()
        topics = info.get("topics_with_message_count") or []
        declared: dict[str, int] = {}
        for row in topics:
            meta = row["topic_metadata"]
            if str(meta.get("serialization_format", "cdr")) != "cdr":
                return None
            name = str(meta["name"])
            declared[name] = declared.get(name, 0) + int(row.get("message_count") or 0)
    except (OSError, YAMLError, KeyError, TypeError, AttributeError, ValueError):
        return None
    if str(info.get("storage_identifier", "")).lower() != "mcap" or len(files) != 1:
        return None
    if mode not in ("", "none") and not (mode == "message" and fmt == "zstd"):
        return None
    file = bag / files[0]
    if file.suffix != ".mcap" or not file.is_file():
        return None
    with file.open("rb") as fh:
        if fh.read(8) != b"\x89MCAP0\r\n":
            return None
    return McapStorage(file, mode == "message", declared)


def _read_mcap_storage(bag: Path, storage: McapStorage, options: ImportOptions) -> FlightLog:
    """A ROS 2 bag in mcap storage through the MCAP importer (its fixed-block fast path,
    about three times rosbags' speed), with the bag's own checks: the role map and
    provenance of ``custom_data``, and ``metadata.yaml``'s counts against those read."""
    from flightlog.importers.mcap.importer import IMPORTER as MCAP

    custom = _custom_data(bag)
    warnings: list[str] = []
    roles = (
        embedded_roles(custom["flightlog.roles"], "the bag's custom metadata", warnings)
        if "flightlog.roles" in custom
        else {}
    )
    log = MCAP.read(storage.file, options, zstd_messages=storage.zstd_messages, embedded=roles)
    log.metadata.source, log.metadata.format = str(bag), "ros2bag"
    log.metadata.warnings.extend(warnings)
    log.metadata.extra.pop("mcap", None)
    table = log.metadata.extra.get("topics") or {}
    got = {t: int(row.get("messages") or 0) for t, row in table.items()}
    short = shortfall(got, storage.declared, "metadata.yaml", _bag_bytes(bag))
    if short is not None:
        log.metadata.warnings.insert(0, short.text())
        log.metadata.extra["lost"] = short.numbers()
    prov = provenance.decode(custom[PROVENANCE_KEY]) if PROVENANCE_KEY in custom else None
    if prov is not None:
        log.metadata.extra[provenance.KEY] = prov
    return log


def _recover_mcap_storage(bag: Path, storage: Path, options: ImportOptions, why: str) -> FlightLog:
    """A ROS 2 bag in mcap storage that rosbags cannot open (e.g. truncated): the recovering
    MCAP reader takes its one storage file, and the log says so."""
    from flightlog.importers.mcap.importer import IMPORTER as MCAP

    meta = bag / "metadata.yaml"
    text = meta.read_text(errors="replace") if meta.is_file() else ""
    zstd = "compression_mode: message" in text.lower() and "zstd" in text.lower()
    log = MCAP.read(storage, options, zstd_messages=zstd)
    log.metadata.source, log.metadata.format = str(bag), "ros2bag"
    prov = _custom_data(bag).get(PROVENANCE_KEY)
    if prov is not None and provenance.decode(prov) is not None:
        log.metadata.extra[provenance.KEY] = provenance.decode(prov)
    log.metadata.warnings.insert(
        0, f"rosbags could not open the bag ({why}); {storage.name} was read directly instead"
    )
    return log


ROS1_IMPORTER = RosbagImporter(1)
ROS2_IMPORTER = RosbagImporter(2)
