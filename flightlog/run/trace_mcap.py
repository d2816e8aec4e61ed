"""A Trace as MCAP, beside the log it came from: open it in Foxglove/Lichtblick or PlotJuggler.

``replay LOG --out replay.mcap`` writes one MCAP file (ROS 2 profile, CDR) with

==========================  ======================================  ===========================
topic                       type                                    content
==========================  ======================================  ===========================
/flightlog/trace/state      flightlog_msgs/msg/ControllerState      every scalar of the Trace
                                                                    (switches, errors, torques,
                                                                    thrusts, motor speeds, z, ...)
                                                                    as float64 fields named like
                                                                    the Trace's columns
/flightlog/trace/q,         geometry_msgs/msg/QuaternionStamped     the attitude and the three
/q_r, /q_j, /q_d                                                    references of (28)-(34),
                                                                    frame ``world`` (ENU)
/flightlog/trace/events     rcl_interfaces/msg/Log                  launches, free falls,
                                                                    recoveries, resets,
                                                                    anomalies, as log lines
the log's own topics        as in the source                        see below
==========================  ======================================  ===========================

Why these types: both tools decode ROS 2 CDR with the ``ros2msg`` schema embedded in the
file, with no plugin and no installed message package.  A flat message of float64
fields shows in PlotJuggler's tree as ``/flightlog/trace/state/gamma_R`` and in
Foxglove's Plot panel as ``/flightlog/trace/state.gamma_R``, one click a curve; a
standard ``QuaternionStamped`` gets PlotJuggler's automatic roll/pitch/yaw and
Foxglove's quaternion fields; ``rcl_interfaces/msg/Log`` is what Foxglove's Log panel
lists.  ROS 2 field names are lower case (the ROS 2 parsers of both tools refuse
others), so three columns are renamed in the message: ``gamma_R`` is ``gamma_r``,
``gamma_Omega`` ``gamma_omega`` and ``F`` ``thrust`` (the channel's ``columns``
metadata maps every field back to its Trace column).  The Trace's ``t`` is a field too,
so the file round-trips exactly; each message's log time and header stamp are
``start_ns + round(t * 1e9)``, on the same clock as the log's own topics.

The log's own topics: when the log was read from an MCAP file or a ROS 1/2 bag, every
topic of that file is copied in unchanged (bytes, encoding, schema; the log's
``--start/--end`` window applies), so the controller's signals lie on the same time axis
as the recording.  Any other format (CSV, ULog, DataFlash, ...) has no ROS topics to copy:
its canonical streams are written as flightlog's own (:mod:`flightlog.writers._ros_msgs`).
Either way ``flightlog replay replay.mcap`` reads the log back from the file (the trace
channels are skipped by every importer) and gives the same Trace.

Units: each trace channel's metadata ``units`` is a JSON table field -> SI unit
(:data:`controller.layout.COLUMN_UNITS`).  Provenance: a Metadata record named
``flightlog.trace`` holds the Trace's metadata (parameters, variant, scaling, source,
source SHA-256, ...), its events and the units, as JSON; a ``flightlog`` record holds the
role -> topic map, so the importer picks the same streams again.
"""

from __future__ import annotations

import heapq
import json
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import COLUMN_UNITS, TRACE_COLUMNS, Trace
from flightlog.errors import LogFormatError, OutputError
from flightlog.fileio import atomic_path
from flightlog.importers.ros.decode import TRACE_PREFIX
from flightlog.log.types import FlightLog

PREFIX = TRACE_PREFIX
STATE_TOPIC = PREFIX + "state"
EVENTS_TOPIC = PREFIX + "events"
QUATERNIONS = ("q", "q_r", "q_j", "q_d")
STATE_TYPE = "flightlog_msgs/msg/ControllerState"
QUAT_TYPE = "geometry_msgs/msg/QuaternionStamped"
LOG_TYPE = "rcl_interfaces/msg/Log"
RECORD = "flightlog.trace"
FRAME = b"world"
FIELD_NAMES = {"F": "thrust"}
"""Trace column -> message field where lower-casing it is not enough (ROS 2 field names
are ``[a-z][a-z0-9_]*``: ``gamma_R`` is ``gamma_r``, ``gamma_Omega`` ``gamma_omega``)."""
_HEADER_DEF = "builtin_interfaces/Time stamp\nstring frame_id\n"
_TIME_DEF = "int32 sec\nuint32 nanosec\n"
_SEP = "=" * 80


def is_trace_topic(topic: str) -> bool:
    """True for the channels this module writes (importers skip them)."""
    return topic.startswith(PREFIX)


def state_columns(trace: Trace) -> list[str]:
    """The Trace columns of the state message: all but the quaternion components."""
    quat = {f"{p}_{c}" for p in QUATERNIONS for c in "wxyz"}
    return [c for c in trace.columns if c not in quat]


def field_name(column: str) -> str:
    """The state message's field for a Trace column."""
    return FIELD_NAMES.get(column, column.lower())


def state_msgdef(columns: list[str]) -> str:
    """The ``ros2msg`` text of the state message, its dependencies appended."""
    body = "std_msgs/Header header\n" + "".join(f"float64 {field_name(c)}\n" for c in columns)
    return (
        f"{body}{_SEP}\nMSG: std_msgs/Header\n{_HEADER_DEF}"
        f"{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME_DEF}"
    )


def quaternion_msgdef() -> str:
    return (
        "std_msgs/Header header\ngeometry_msgs/Quaternion quaternion\n"
        f"{_SEP}\nMSG: std_msgs/Header\n{_HEADER_DEF}"
        f"{_SEP}\nMSG: builtin_interfaces/Time\n{_TIME_DEF}"
        f"{_SEP}\nMSG: geometry_msgs/Quaternion\n"
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    )


def cdr_rows(t_ns: npt.NDArray[np.int64], values: npt.NDArray[np.float64]) -> list[bytes]:
    """CDR (little endian) of ``std_msgs/Header header`` (frame ``world``) followed by
    ``values.shape[1]`` float64 fields, one payload per row, built as one numpy block.

    Layout (offsets after the 4-byte encapsulation header): ``sec`` int32 at 0,
    ``nanosec`` uint32 at 4, ``frame_id`` length (uint32, with its NUL) at 8, the text
    at 12, padding to 8-byte alignment, the float64s from 24.
    """
    n, k = values.shape
    body = 24 + 8 * k
    out = np.zeros((n, 4 + body), np.uint8)
    out[:, 1] = 1  # CDR_LE
    sec, nsec = np.divmod(t_ns, 1_000_000_000)
    out[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    out[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    out[:, 12:16] = np.frombuffer(np.uint32(len(FRAME) + 1).astype("<u4").tobytes(), np.uint8)
    out[:, 16 : 16 + len(FRAME)] = np.frombuffer(FRAME, np.uint8)
    out[:, 28:] = np.ascontiguousarray(values, "<f8").view(np.uint8).reshape(n, 8 * k)
    return [bytes(r) for r in out]


def _stamps(trace: Trace) -> npt.NDArray[np.int64]:
    start = int(trace.metadata.get("start_ns") or 0)
    return start + np.round(trace.time * 1e9).astype(np.int64)


def event_lines(trace: Trace) -> list[tuple[float, str, int]]:
    """``(t [s], text, level)`` of the Trace's events, in time order (level: ROS 2's
    20 INFO, 30 WARN)."""
    ev = trace.events
    out: list[tuple[float, str, int]] = []
    out += [(t, "launch detected (gamma_mu >= 0.5)", 20) for t in ev.launches]
    for a, b in ev.free_falls:
        out.append((a, f"free fall starts (gamma_a < 0.5), lasts {b - a:.3f} s", 20))
        out.append((b, "free fall ends (gamma_a >= 0.5)", 20))
    out += [(t, "recovered: handover to the pilot (gamma_R >= 0.5)", 20) for t in ev.recoveries]
    out += [(t, "reset after landing (gamma_mu < 0.5)", 20) for t in ev.resets]
    out += [(a.t, f"anomaly, {a.kind}: {a.text}", 30) for a in ev.anomalies]
    return sorted(out, key=lambda e: e[0])


def _event_payloads(trace: Trace, start_ns: int) -> list[tuple[int, bytes]]:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    out = []
    for t, text, level in event_lines(trace):
        t_ns = start_ns + round(t * 1e9)
        if t_ns < 0:
            continue
        sec, nsec = divmod(t_ns, 1_000_000_000)
        msg = T[LOG_TYPE](
            stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec),
            level=level,
            name="flightlog.trace",
            msg=text,
            file="",
            function="",
            line=0,
        )
        out.append((t_ns, bytes(store.serialize_cdr(msg, LOG_TYPE))))
    return out


def _trace_messages(
    trace: Trace, path: Path
) -> tuple[list[tuple[str, str, str, dict[str, str]]], Any]:
    """Channel specs ``(topic, type, schema text, metadata)`` and a function yielding
    ``(log_ns, channel index, payload)`` of every trace message in time order."""
    t_ns = _stamps(trace)
    if len(t_ns) and int(t_ns[0]) < 0:
        raise OutputError(path, "the Trace's ticks are stamped before the Unix epoch")
    cols = state_columns(trace)
    units = {field_name(c): COLUMN_UNITS.get(c, "") for c in cols}
    specs = [
        (
            STATE_TOPIC,
            STATE_TYPE,
            state_msgdef(cols),
            {
                "units": json.dumps(units),
                "columns": json.dumps(dict(zip(units, cols, strict=True))),
            },
        )
    ]
    blocks = [cdr_rows(t_ns, np.stack([trace[c] for c in cols], axis=1))]
    for p in QUATERNIONS:
        unit = {f"quaternion.{c}": "1" for c in "xyzw"}
        specs.append((PREFIX + p, QUAT_TYPE, quaternion_msgdef(), {"units": json.dumps(unit)}))
        blocks.append(cdr_rows(t_ns, np.stack([trace[f"{p}_{c}"] for c in "xyzw"], axis=1)))
    start = int(trace.metadata.get("start_ns") or 0)
    events = _event_payloads(trace, start)

    def messages() -> Iterator[tuple[int, int, bytes]]:
        ev = iter(events)
        nxt = next(ev, None)
        for i, tn in enumerate(t_ns.tolist()):
            while nxt is not None and nxt[0] <= tn:
                yield nxt[0], len(blocks), nxt[1]
                nxt = next(ev, None)
            for k, block in enumerate(blocks):
                yield tn, k, block[i]
        while nxt is not None:
            yield nxt[0], len(blocks), nxt[1]
            nxt = next(ev, None)

    from flightlog.writers._ros_msgs import Serializer

    log_def, _ = Serializer(ros1=False).msgdef(LOG_TYPE)
    specs.append((EVENTS_TOPIC, LOG_TYPE, log_def, {}))
    return specs, messages


def _record(trace: Trace) -> dict[str, str]:
    units = {c: COLUMN_UNITS.get(c, "") for c in trace.columns}
    return {
        "metadata": json.dumps(trace.metadata, default=str),
        "events": json.dumps(trace.events.to_dict(), default=str),
        "units": json.dumps(units),
        "columns": json.dumps(list(trace.columns)),
        "field_names": json.dumps({c: field_name(c) for c in state_columns(trace)}),
    }


def write_trace_mcap(trace: Trace, path: str | Path, log: FlightLog | None = None) -> Path:
    """Write ``trace`` (and, when given, its ``log``'s topics) to the MCAP file ``path``.

    ``log``: the FlightLog the Trace was replayed from; its source file's topics are
    copied in (MCAP, bags) or its canonical streams written (other formats).  Without a
    log (``convert TRACE.parquet out.mcap``) the file holds the Trace alone.
    """
    from mcap.writer import CompressionType, Writer

    from flightlog.writers.mcap import _library

    p = Path(path)
    specs, trace_msgs = _trace_messages(trace, p)
    with ExitStack() as stack:
        log_part = _log_part(log, p, stack) if log is not None else None
        tmp = stack.enter_context(atomic_path(p))
        fh = stack.enter_context(tmp.open("wb"))
        w = Writer(fh, chunk_size=256 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library=_library())
        w.add_metadata(RECORD, _record(trace))
        if log_part is not None:
            w.add_metadata("flightlog", log_part.record)
        ids = []
        for topic, msgtype, text, meta in specs:
            sid = w.register_schema(name=msgtype, encoding="ros2msg", data=text.encode())
            ids.append(w.register_channel(topic, "cdr", sid, metadata=meta))
        streams = [((tn, ids[k], d) for tn, k, d in trace_msgs())]
        if log_part is not None:
            base = len(ids)
            for topic, enc, sname, senc, sdata in log_part.channels:
                sid = w.register_schema(name=sname, encoding=senc, data=sdata)
                ids.append(w.register_channel(topic, enc, sid))
            streams.append(((tn, ids[base + k], d) for tn, k, d in log_part.messages()))
        seq: dict[int, int] = {}
        for tn, cid, data in heapq.merge(*streams, key=lambda m: m[0]):
            seq[cid] = seq.get(cid, 0) + 1
            w.add_message(cid, log_time=tn, data=data, publish_time=tn, sequence=seq[cid])
        w.finish()  # type: ignore[no-untyped-call]
    if log_part is not None:
        from flightlog.writers._carry import not_carried

        not_carried(p, log_part.notes)
    return p


class _LogPart:
    """The log's channels for the Trace file: ``(topic, encoding, schema name, schema
    encoding, schema bytes)``, their messages ``(log_ns, index, payload)`` in time order,
    the ``flightlog`` record and notes on what could not be copied."""

    def __init__(self) -> None:
        self.channels: list[tuple[str, str, str, str, bytes]] = []
        self.messages: Any = lambda: iter(())
        self.record: dict[str, str] = {}
        self.notes: list[str] = []


def _log_part(log: FlightLog, path: Path, stack: ExitStack) -> _LogPart:
    from flightlog.importers.ros.decode import normalize_type
    from flightlog.writers._carry import carry, merged
    from flightlog.writers._ros_msgs import (
        ROSOUT,
        Serializer,
        event_messages,
        own_messages,
        prepare,
        role_map,
    )

    part = _LogPart()
    if log.metadata.format in ("mcap", "ros1bag", "ros2bag"):
        every = dict(log.metadata.extra.get("topics") or {})
        every = {t: row for t, row in every.items() if not is_trace_topic(t)}
        got = carry(log, "mcap", set(), stack, topics=every)
        part.notes = got.notes
        for rt in got.topics:
            name = normalize_type(rt.msgtype) if rt.encoding == "ros1" else rt.msgtype
            part.channels.append((rt.topic, rt.encoding, name, rt.schema_encoding, rt.schema))
        part.messages = got.messages
        roles = {r: t for t, row in every.items() for r in row.get("roles") or []}
        part.record = {"roles": json.dumps(roles)}
        return part
    topics, notes = prepare(log, path)
    ser = Serializer(ros1=False)
    ev_type, events, ev_notes = event_messages(log, ser)
    part.notes = notes + ev_notes
    for tp in topics:
        text, _ = ser.msgdef(tp.msgtype)
        part.channels.append((tp.name, "cdr", tp.msgtype, "ros2msg", text.encode()))
    if events:
        text, _ = ser.msgdef(ev_type)
        part.channels.append((ROSOUT, "cdr", ev_type, "ros2msg", text.encode()))
    from flightlog.writers._carry import Carried

    part.messages = lambda: merged(own_messages(topics, ser), events, Carried(), len(topics))
    part.record = {"roles": json.dumps(role_map(topics))}
    return part


# ---- reading ---------------------------------------------------------------------------


def is_trace_mcap(path: Path) -> bool:
    """True when ``path`` is an MCAP file holding a flightlog Trace."""
    try:
        return _trace_record(path) is not None
    except (OSError, LogFormatError):
        return False


def _trace_record(path: Path) -> dict[str, str] | None:
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        if fh.read(8) != b"\x89MCAP0\r\n":
            return None
        fh.seek(0)
        try:
            reader = make_reader(fh)
            for rec in reader.iter_metadata():
                if rec.name == RECORD:
                    return dict(rec.metadata)
        except Exception as err:  # mcap raises many types on a damaged file
            raise LogFormatError(path, f"not a readable Trace MCAP: {err}") from err
    return None


def read_trace_mcap(path: str | Path) -> Trace:
    """The Trace of an MCAP file written by :func:`write_trace_mcap`, decoded from its
    channels (the ``flightlog.trace`` record gives its metadata and column names)."""
    from mcap.reader import make_reader

    p = Path(path)
    record = _trace_record(p)
    if record is None:
        raise LogFormatError(p, "an MCAP file without a flightlog Trace (no 'flightlog.trace')")
    meta = json.loads(record.get("metadata") or "{}")
    cols: list[str] = json.loads(record.get("columns") or "[]") or list(TRACE_COLUMNS)
    quat = {f"{q}_{c}" for q in QUATERNIONS for c in "wxyz"}
    state = [c for c in cols if c not in quat]
    rows: dict[str, list[bytes]] = {STATE_TOPIC: [], **{PREFIX + q: [] for q in QUATERNIONS}}
    try:
        with p.open("rb") as fh:
            for _, ch, msg in make_reader(fh).iter_messages(topics=list(rows)):
                rows[ch.topic].append(msg.data)
    except Exception as err:  # mcap raises many types on a damaged file
        raise LogFormatError(p, f"damaged Trace MCAP: {err}") from err
    n = len(rows[STATE_TOPIC])
    if n == 0 or any(len(v) != n for v in rows.values()):
        raise LogFormatError(p, "a Trace MCAP whose trace channels are empty or of unequal length")
    columns: dict[str, npt.NDArray[np.float64]] = {}
    values = _floats(rows[STATE_TOPIC], len(state), p)
    for i, c in enumerate(state):
        columns[c] = values[:, i]
    for q in QUATERNIONS:
        v = _floats(rows[PREFIX + q], 4, p)
        for i, c in enumerate("xyzw"):
            columns[f"{q}_{c}"] = v[:, i]
    missing = [c for c in TRACE_COLUMNS if c not in columns]
    if missing:
        raise LogFormatError(p, f"a Trace MCAP without column(s) {', '.join(missing[:5])}")
    data = np.stack([columns[c] for c in TRACE_COLUMNS], axis=1)
    return Trace.from_array(np.ascontiguousarray(data), meta)


def _floats(payloads: list[bytes], k: int, path: Path) -> npt.NDArray[np.float64]:
    """The ``k`` float64 fields after the ``world`` header of :func:`cdr_rows` payloads."""
    size = 28 + 8 * k
    if any(len(b) != size for b in payloads):
        raise LogFormatError(path, "a Trace MCAP message of an unexpected size")
    block = np.frombuffer(b"".join(payloads), np.uint8).reshape(len(payloads), size)
    return block[:, 28:].copy().view("<f8").reshape(len(payloads), k).astype(np.float64)
