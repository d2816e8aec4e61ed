"""The source file's other topics, carried into a converted file (``convert`` loses nothing
the target can hold).

A flightlog writer writes the canonical streams as its own topics (:mod:`._ros_msgs`).
Every *other* topic of the source (one no role was taken from: ``/ardrone/mag``, a
``/tf_static``, a camera) is copied too, message by message, from the source file
itself:

* into MCAP unchanged: the raw bytes, their encoding (ROS 1, CDR, protobuf, JSON) and
  their schema, whatever they are (an MCAP file may mix encodings);
* into a ROS 1 bag: ROS 1 messages unchanged (definition and MD5); CDR messages
  re-encoded by rosbags (``cdr_to_ros1``, the same fields) with the ROS 1 definition;
* into a ROS 2 bag: CDR messages unchanged (definition, RIHS01); ROS 1 messages
  re-encoded (``ros1_to_cdr``);
* what a target cannot hold (protobuf or JSON into a bag, a ULog's or CSV's other
  topics, a topic whose type cannot be re-encoded) is listed in the one warning of
  the write (:func:`not_carried`).

The copy keeps each message's log time and respects the log's ``--start/--end``
window.  A damaged ROS 1 bag's other topics come from the salvage reader's walk
(:func:`flightlog.importers.ros.bag1_salvage.salvage_raw`: every intact chunk, as the
import read it).  A source rosbags or the MCAP reader cannot open again (a truncated
MCAP) carries nothing more, and the warning says so.
"""

from __future__ import annotations

import heapq
import warnings
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from flightlog.errors import FlightlogWarning
from flightlog.log.types import FlightLog

Convert = Callable[[bytes], bytes]


@dataclass
class RawTopic:
    """One source topic as a target will write it."""

    topic: str
    msgtype: str
    """rosbags spelling, ``pkg/msg/Type``."""
    encoding: str
    """message encoding in the target: ``ros1``, ``cdr``, ``protobuf``, ``json``, ..."""
    schema_encoding: str
    """MCAP schema encoding: ``ros1msg``, ``ros2msg``, ``ros2idl``, ``protobuf``, ..."""
    schema: bytes
    digest: str = ""
    """MD5 (ROS 1) or RIHS01 (ROS 2) of the definition, "" when not needed."""
    convert: Convert | None = None
    """Re-encoding applied to every message (None: bytes unchanged)."""


@dataclass
class Carried:
    """What will be copied, and what could not be."""

    topics: list[RawTopic] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    messages: Callable[[], Iterator[tuple[int, int, bytes]]] = lambda: iter(())
    """``(log_ns, index into topics, payload)`` in time order."""
    count: int = 0
    """How many messages :attr:`messages` yields (for the writer's own record of the total)."""


def other_topics(log: FlightLog) -> dict[str, dict[str, Any]]:
    """The source's topics that no stream was taken from (``metadata.extra["topics"]``)."""
    table = log.metadata.extra.get("topics") or {}
    return {t: row for t, row in table.items() if not row.get("roles")}


def _window_ns(log: FlightLog) -> tuple[int | None, int | None]:
    win = log.metadata.extra.get("window") or {}
    return win.get("start_ns"), win.get("end_ns")


def _typename(name: str) -> str:
    from flightlog.importers.mcap.importer import ros_typename

    return ros_typename(name)


def describe_topics(topics: dict[str, dict[str, Any]], why: str) -> str:
    names = [
        f"{t} ({row.get('type', '?')}, {row.get('messages')} msgs)" for t, row in topics.items()
    ]
    shown = ", ".join(names[:6]) + (f" and {len(names) - 6} more" if len(names) > 6 else "")
    return f"{shown}: {why}"


class _Store:
    """A typestore that learns the source's definitions and re-encodes between ROS 1/2.

    It starts from the Humble definitions: rosbags' converters expect the ROS 2
    ``std_msgs/Header`` (no ``seq``) and add or drop the ROS 1 ``seq`` themselves.  A
    source type whose fields differ from Humble's of the same name is refused.
    """

    def __init__(self) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.store = get_typestore(Stores.ROS2_HUMBLE)
        self.ros1 = get_typestore(Stores.ROS1_NOETIC)  # the ROS 1 definitions and MD5s

    def learn(self, msgtype: str, schema_encoding: str, text: str) -> None:
        from rosbags.typesys import get_types_from_idl, get_types_from_msg

        types = (
            get_types_from_idl(text)
            if schema_encoding == "ros2idl"
            else get_types_from_msg(text, msgtype)
        )
        known = self.store.fielddefs
        if msgtype in known and msgtype in types:
            mine = [f[0] for f in known[msgtype][1]]
            theirs = [f[0] for f in types[msgtype][1]]
            if mine != theirs:
                raise ValueError(f"its fields {theirs} differ from the standard {mine}")
        self.store.register({k: v for k, v in types.items() if k not in known})
        self.ros1.register({k: v for k, v in types.items() if k not in self.ros1.fielddefs})

    def retarget(self, t: RawTopic, target: str) -> RawTopic:
        """``t`` as the ROS 1 (``ros1``) or ROS 2 (``ros2``) target writes it."""
        s = self.store
        if target == "ros1":
            if t.encoding == "ros1" and t.digest:
                return t  # unchanged: bytes, definition, MD5
            text, md5 = self.ros1.generate_msgdef(t.msgtype, ros_version=1)
            conv = None if t.encoding == "ros1" else _conv(s.cdr_to_ros1, t.msgtype)
            return RawTopic(t.topic, t.msgtype, "ros1", "ros1msg", text.encode(), md5, conv)
        rihs01 = s.hash_rihs01(t.msgtype)
        if t.encoding == "cdr":
            return replace(t, digest=rihs01)
        text, _ = s.generate_msgdef(t.msgtype, ros_version=2)
        conv = _conv(s.ros1_to_cdr, t.msgtype)
        return RawTopic(t.topic, t.msgtype, "cdr", "ros2msg", text.encode(), rihs01, conv)


def _conv(fn: Callable[[bytes, str], Any], msgtype: str) -> Convert:
    return lambda raw: bytes(fn(raw, msgtype))


def carry(
    log: FlightLog,
    target: str,
    taken: set[str],
    stack: ExitStack,
    topics: dict[str, dict[str, Any]] | None = None,
) -> Carried:
    """The other topics of ``log``'s source (or the ``topics`` named), as ``target``
    (``mcap``, ``ros1``, ``ros2``) writes them; readers stay open in ``stack`` until the
    write ends."""
    others = other_topics(log) if topics is None else topics
    out = Carried()
    if not others:
        return out
    fmt, source = log.metadata.format, Path(log.metadata.source)
    job = _Job(log, others, target, taken, stack)
    try:
        if fmt == "ros1bag" and log.metadata.extra.get("lost"):
            return _from_salvage(job, source)
        if fmt in ("ros1bag", "ros2bag"):
            return _from_bag(job, source, fmt)
        if fmt == "mcap":
            return _from_mcap(job, source)
    except Exception as err:  # the source no longer opens (salvaged, changed): carry nothing
        out.notes.append(describe_topics(others, f"the source could not be read again ({err})"))
        return out
    out.notes.append(describe_topics(others, f"a {fmt} topic is not a ROS message"))
    return out


def _split(
    raw: list[RawTopic], target: str, store: _Store, taken: set[str]
) -> tuple[list[RawTopic], list[int], list[str]]:
    """Target forms of ``raw`` (index map back into ``raw``) and notes on what cannot go."""
    kept, index, notes = [], [], []
    for i, t in enumerate(raw):
        name = t.topic if t.topic not in taken else f"/source{t.topic}"
        if name != t.topic:
            notes.append(f"{t.topic} written as {name} (flightlog's own {t.topic} is there)")
        t = replace(t, topic=name)
        if target != "mcap":
            if t.encoding not in ("ros1", "cdr"):
                notes.append(f"{t.topic} ({t.encoding} messages cannot go into a ROS bag)")
                continue
            try:
                store.learn(t.msgtype, t.schema_encoding, t.schema.decode())
                t = store.retarget(t, target)
            except Exception as err:  # an exotic definition rosbags cannot re-encode
                notes.append(f"{t.topic} ({t.msgtype} cannot be re-encoded: {err})")
                continue
        kept.append(t)
        index.append(i)
    return kept, index, notes


@dataclass
class _Job:
    """One carry: the log, its other topics, the target and the names already taken."""

    log: FlightLog
    others: dict[str, dict[str, Any]]
    target: str
    taken: set[str]
    stack: ExitStack


def _from_bag(job: _Job, source: Path, fmt: str) -> Carried:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import Stores, get_typestore

    from flightlog.importers.ros.ros2_storage import readable_bag

    path = source
    if fmt == "ros2bag":
        path = source.parent if source.is_file() else source
        storage = source if source.is_file() and source.suffix == ".db3" else None
        path, _ = job.stack.enter_context(readable_bag(path, storage))
    default = get_typestore(Stores.ROS2_HUMBLE) if fmt == "ros2bag" else None
    reader = job.stack.enter_context(AnyReader([path], default_typestore=default))
    conns = [c for c in reader.connections if c.topic in job.others]
    raw: list[RawTopic] = []
    by_id: dict[int, int] = {}
    for c in conns:
        enc = "ros1" if fmt == "ros1bag" else getattr(c.ext, "serialization_format", "cdr")
        idl = c.msgdef.format == MessageDefinitionFormat.IDL
        schema_enc = "ros1msg" if enc == "ros1" else "ros2idl" if idl else "ros2msg"
        text = c.msgdef.data or reader.typestore.generate_msgdef(c.msgtype, ros_version=2)[0]
        by_id[c.id] = len(raw)
        raw.append(RawTopic(c.topic, c.msgtype, enc, schema_enc, text.encode(), c.digest))
    out = Carried()
    out.topics, index, out.notes = _split(raw, job.target, _Store(), job.taken)
    slot = {src: k for k, src in enumerate(index)}
    lo, hi = _window_ns(job.log)

    def messages() -> Iterator[tuple[int, int, bytes]]:
        for c, t, data in reader.messages(connections=conns, start=lo, stop=None):
            k = slot.get(by_id[c.id])
            if k is None or (hi is not None and t > hi):
                continue
            tp = out.topics[k]
            yield t, k, data if tp.convert is None else tp.convert(data)

    out.messages = messages
    if lo is None and hi is None:
        out.count = sum(c.msgcount for c in conns if slot.get(by_id[c.id]) is not None)
    else:
        out.count = sum(1 for _ in messages())
    return out


def _from_salvage(job: _Job, source: Path) -> Carried:
    """:func:`_from_bag` for a damaged ROS 1 bag: rosbags stops at the damage, so the messages
    come from the salvage reader's walk (every intact chunk), undecoded."""
    from flightlog.importers.ros.bag1_salvage import salvage_raw

    conns, kept = salvage_raw(source, set(job.others))
    raw: list[RawTopic] = []
    by_id: dict[int, int] = {}
    for cid, c in conns.items():
        by_id[cid] = len(raw)
        raw.append(RawTopic(c.topic, c.msgtype, "ros1", "ros1msg", c.definition.encode(), c.md5))
    out = Carried()
    out.topics, index, out.notes = _split(raw, job.target, _Store(), job.taken)
    slot = {src: k for k, src in enumerate(index)}
    lo, hi = _window_ns(job.log)

    def messages() -> Iterator[tuple[int, int, bytes]]:
        for t, cid, data in kept:
            k = slot.get(by_id[cid])
            if k is None or (lo is not None and t < lo) or (hi is not None and t > hi):
                continue
            tp = out.topics[k]
            yield t, k, data if tp.convert is None else tp.convert(data)

    out.messages = messages
    out.count = sum(1 for _ in messages())
    return out


def _from_mcap(job: _Job, source: Path) -> Carried:
    from mcap.reader import make_reader

    fh = job.stack.enter_context(source.open("rb"))
    reader = make_reader(fh)
    summary = reader.get_summary()
    if summary is None:
        raise ValueError("no summary (a truncated MCAP)")
    raw: list[RawTopic] = []
    by_id: dict[int, int] = {}
    for cid, ch in summary.channels.items():
        if ch.topic not in job.others:
            continue
        sc = summary.schemas.get(ch.schema_id)
        name = _typename(sc.name) if sc is not None else ch.topic
        by_id[cid] = len(raw)
        raw.append(
            RawTopic(
                ch.topic,
                name,
                ch.message_encoding,
                sc.encoding if sc is not None else "",
                sc.data if sc is not None else b"",
            )
        )
    out = Carried()
    out.topics, index, out.notes = _split(raw, job.target, _Store(), job.taken)
    slot = {src: k for k, src in enumerate(index)}
    keep = [ch.topic for cid, ch in summary.channels.items() if by_id.get(cid) in slot]
    lo, hi = _window_ns(job.log)

    def messages() -> Iterator[tuple[int, int, bytes]]:
        for _, ch, msg in reader.iter_messages(
            topics=keep, start_time=lo, end_time=None if hi is None else hi + 1
        ):
            k = slot[by_id[ch.id]]
            tp = out.topics[k]
            yield msg.log_time, k, msg.data if tp.convert is None else tp.convert(msg.data)

    out.messages = messages
    stats = summary.statistics
    if lo is None and hi is None and stats is not None:
        counts = stats.channel_message_counts
        out.count = sum(counts.get(cid, 0) for cid, k in by_id.items() if k in slot)
    else:
        out.count = sum(1 for _ in messages())
    return out


def merged(
    own: Iterator[tuple[int, int, bytes]],
    events: list[tuple[int, bytes]],
    carried: Carried,
    offset: int,
) -> Iterator[tuple[int, int, bytes]]:
    """flightlog's messages (topics ``0..offset-1``), its events (topic ``offset``, when
    any) and the carried ones in one time order; carried topic ``k`` becomes
    ``offset + (1 if events else 0) + k``."""
    ev = ((t, offset, d) for t, d in events)
    base = offset + (1 if events else 0)
    theirs = ((t, base + k, d) for t, k, d in carried.messages())
    return heapq.merge(own, ev, theirs, key=lambda m: m[0])


def not_carried(path: Path, notes: list[str]) -> None:
    """One warning listing everything the output could not hold (nothing when empty)."""
    if notes:
        warnings.warn(
            f"not carried into {path.name}: " + "; ".join(notes), FlightlogWarning, stacklevel=3
        )
