"""From per-topic sinks to a :class:`~flightlog.log.types.FlightLog`: roles, time base, metadata.

Which topic feeds which role, in order of precedence: ``--topic ROLE=TOPIC``;
the ``[topics]`` table of a ``--mapping`` TOML file; the role map a flightlog
writer embedded in the file; detection by message type
(:mod:`flightlog.importers.ros.decode`).  When
several topics could feed a role, dedicated types win (QuaternionStamped, then
poses, then Odometry for attitude; Odometry, then Range for altitude), then
the topic with most messages.  For attitude the IMU's own orientation comes
first when its covariance says it is valid (REP-145: ``orientation_covariance[0]
= -1`` means none): it is the same sensor's estimate, in the same body frame,
where wheel odometry or a motion-capture pose is another sensor's; the choice
is recorded in ``metadata.extra["attitude_source"]``.  A candidate without one
usable sample (e.g. all-zero quaternions) gives way to the next.

Time: ``--time-source auto`` (the default) uses the log (receive) times unless
they arrive in bursts (:func:`bursts`: a 20 Hz sensor whose messages are
logged in pairs 0.7 ms apart reads as 1358 Hz with false gaps), then the
header stamps of every stream, saying so; ``log`` and ``header`` are taken as
asked (``log`` with bursts warns).  Relative times are computed in integer
nanoseconds before the conversion to float seconds.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.fileio import read_text
from flightlog.importers import ImportOptions
from flightlog.importers.inventory import TopicStats, roles_by_topic, topic_row
from flightlog.importers.role_columns import RoleFrame, role_frame
from flightlog.importers.ros.decode import ALLOWED_ROLES, NO_STAMP, JoyMapping, auto_roles, kind_of
from flightlog.importers.ros.decode import normalize_type as norm
from flightlog.importers.ros.rosout import RosoutEvents
from flightlog.importers.ros.tf import StaticTransforms, describe_mounting, mount_imu
from flightlog.importers.streams import TopicSink
from flightlog.log.types import ROLES, FlightLog, LogMetadata

TIME_SOURCES = ("auto", "log", "header")
BURST_RATIO = 0.25
"""Receive times are bursts when their median step is under this fraction of the stamps'."""

KIND_RANK: dict[str, dict[str, int]] = {
    "attitude": {"quat": 0, "pose": 1, "odom": 2, "imu": 3},
    "altitude": {"odom": 0, "range": 1, "pose": 2, "scalar": 3},
    "pilot": {"pose": 0, "quat": 1, "joy": 2, "scalar": 3},
}


@dataclass(frozen=True)
class Plan:
    """What the user asked for, resolved once per import."""

    overrides: dict[str, str] = field(default_factory=dict)
    joy: JoyMapping = field(default_factory=JoyMapping)
    time_source: str = "auto"
    embedded: dict[str, str] = field(default_factory=dict)

    def wants(self, topic: str, msgtype: str) -> bool:
        """Whether to decode ``topic``: a supported type that may feed some role."""
        kind = kind_of(msgtype)
        if kind is None:
            return False
        named = topic in self.overrides.values() or topic in self.embedded.values()
        return named or bool(auto_roles(kind, topic)) or kind == "imu"


def make_plan(path: Path, options: ImportOptions) -> Plan:
    """Validate ``options`` and read its topic-map TOML (``[topics]``, ``[joy]``)."""
    if options.time_source not in TIME_SOURCES:
        raise LogFormatError(
            path, f"time source must be 'auto', 'log' or 'header', not {options.time_source!r}"
        )
    topics: dict[str, str] = {}
    joy = JoyMapping()
    if options.mapping is not None:
        m = options.mapping
        try:
            table = tomllib.loads(read_text(m, "--mapping file"))
        except tomllib.TOMLDecodeError as err:
            raise LogFormatError(m, f"cannot read the topic map: {err}") from err
        unknown = sorted(set(table) - {"topics", "joy"})
        if unknown:
            raise LogFormatError(
                m, f"unknown table(s) {', '.join(unknown)} (a topic map has [topics], [joy])"
            )
        topics = {str(k): str(v) for k, v in table.get("topics", {}).items()}
        try:
            joy = JoyMapping.from_table(table.get("joy", {}))
        except (TypeError, ValueError) as err:
            raise LogFormatError(m, f"bad [joy] entry: {err}") from err
    topics.update(options.topics)
    for role in topics:
        if role not in ROLES:
            raise MissingStreamError(path, role, f"unknown role (known: {', '.join(ROLES)})")
    return Plan(overrides=topics, joy=joy, time_source=options.time_source)


def _check_override(path: Path, role: str, topic: str, types: Mapping[str, str]) -> None:
    if topic not in types:
        have = ", ".join(f"{t} ({norm(m)})" for t, m in sorted(types.items())) or "none"
        raise MissingStreamError(path, role, f"topic {topic!r} is not in the log (topics: {have})")
    kind = kind_of(types[topic])
    if kind is None or role not in ALLOWED_ROLES[kind]:
        raise MissingStreamError(
            path,
            role,
            f"topic {topic!r} is {norm(types[topic])}, which cannot give the {role} stream",
        )


def _ranked(role: str, sinks: Mapping[str, TopicSink], plan: Plan) -> list[TopicSink]:
    """Candidate sinks for ``role`` by precedence (see the module docstring)."""
    if role in plan.overrides:
        return [sinks[plan.overrides[role]]]
    cands = [s for s in sinks.values() if role in auto_roles(s.kind, s.topic)]
    rank = KIND_RANK.get(role, {})
    cands.sort(key=lambda s: (rank.get(s.kind, 9), -s.count, s.topic))
    first = plan.embedded.get(role, "")
    if first in sinks and sinks[first] in cands:
        cands.remove(sinks[first])
        cands.insert(0, sinks[first])
    return cands


def _candidates(
    role: str, sinks: Mapping[str, TopicSink], plan: Plan, imu: TopicSink | None
) -> tuple[list[TopicSink], TopicSink | None]:
    """``_ranked`` plus, for attitude, the chosen IMU's own orientation: first unless the
    user or the writer's role map named another topic."""
    cands = _ranked(role, sinks, plan)
    if role != "attitude" or role in plan.overrides or imu is None:
        return cands, None
    if plan.embedded.get(role) in sinks and cands and cands[0].topic == plan.embedded[role]:
        return [*cands, imu], imu
    return [imu, *cands], imu


def _choose_frames(
    sinks: Mapping[str, TopicSink], plan: Plan, meta: LogMetadata, path: Path
) -> list[RoleFrame]:
    """One frame per role that has a usable candidate (see the module docstring)."""
    frames: list[RoleFrame] = []
    imu_sink: TopicSink | None = None
    for role in ROLES:
        cands, own = _candidates(role, sinks, plan, imu_sink)
        for sink in cands:
            rf = role_frame(role, sink, plan.joy)
            if rf is None:
                if role in plan.overrides:
                    raise MissingStreamError(
                        path, role, f"topic {sink.topic!r} has no usable sample"
                    )
                continue
            frames.append(rf)
            if role == "imu":
                imu_sink = sink
            if role == "attitude":
                meta.extra["attitude_source"] = {
                    "topic": sink.topic,
                    "type": norm(sink.msgtype),
                    "imu_orientation": sink is own,
                    "same_sensor_as_imu": imu_sink is not None and sink is imu_sink,
                }
            others = [c.topic for c in cands if c is not sink and role_frame(role, c, plan.joy)]
            chosen = role in plan.overrides or plan.embedded.get(role) == sink.topic
            if others and not chosen:  # the writer's embedded role map is no ambiguity
                what = f"{sink.topic} orientation (the IMU's own)" if sink is own else sink.topic
                meta.warnings.append(
                    f"{role}: using {what}; also found {', '.join(others)} "
                    f"(choose with --topic {role}=TOPIC)"
                )
            break
    return frames


def bursts(rf: RoleFrame) -> tuple[float, float] | None:
    """(median receive step, median stamp step) [s] when ``rf``'s receive times arrive in
    bursts while its header stamps are regular; None otherwise."""
    if len(rf.log_ns) < 20:
        return None
    stamps = rf.stamp_ns
    if not ((stamps != NO_STAMP) & (stamps != 0)).all():
        return None
    ds = np.diff(stamps)
    if np.mean(ds > 0) < 0.95:
        return None
    # one difference array at a time, each its own median's scratch: 16 B per sample less
    # at the import's peak than two of them and a copy (``benchmarks/bench_import.py``)
    step_stamp = float(np.median(ds, overwrite_input=True)) * 1e-9
    del ds
    step_log = float(np.median(np.diff(rf.log_ns), overwrite_input=True)) * 1e-9
    if step_stamp > 0 and step_log < BURST_RATIO * step_stamp:
        return step_log, step_stamp
    return None


def _time_source(frames: list[RoleFrame], plan: Plan, meta: LogMetadata) -> str:
    """``log`` or ``header`` for this import (``auto`` resolved), with the reason recorded."""
    bursty = [(rf, b) for rf in frames if (b := bursts(rf)) is not None]
    if not bursty:
        return "header" if plan.time_source == "header" else "log"
    rf, (step_log, step_stamp) = bursty[0]
    what = (
        f"the receive (log) times of {rf.topic} arrive in bursts (median step "
        f"{step_log * 1e3:.2g} ms, {1 / max(step_log, 1e-12):.0f} Hz) while its header stamps "
        f"are {step_stamp * 1e3:.3g} ms apart ({1 / step_stamp:.3g} Hz)"
    )
    if plan.time_source == "log":
        meta.warnings.append(f"time: {what}: rates and gaps are false; use --time-source header")
        return "log"
    if plan.time_source == "auto":
        meta.warnings.append(
            f"time: {what}: the header stamps of every stream are used "
            "(--time-source log keeps the receive times)"
        )
    return "header"


_NO_TIMES = np.zeros(0, np.int64)
_SLICE = 1 << 20


def _seconds_since(t: np.ndarray, start: int) -> np.ndarray:
    """``(t - start) * 1e-9`` [s] of times ``t`` [ns]: the difference in integer ns first (no
    precision lost to the epoch), a million rows at a time (no full-length int64 temporary:
    8 B per sample less at the import's peak, ``benchmarks/bench_import.py``)."""
    rel = np.empty(len(t), np.float64)
    for a in range(0, len(t), _SLICE):
        rel[a : a + _SLICE] = t[a : a + _SLICE] - start
    rel *= 1e-9
    return rel


def _time_base(rf: RoleFrame, source: str, warn: list[str]) -> np.ndarray:
    """Per-row time [ns] from ``source``."""
    t = rf.log_ns
    if source == "header":
        have = rf.stamp_ns != NO_STAMP
        if not have.any():
            warn.append(f"{rf.role}: {rf.topic} has no header stamps; log time used")
        elif not (rf.stamp_ns[have] != 0).any():
            warn.append(f"{rf.role}: every header stamp of {rf.topic} is zero; log time used")
        else:
            t = np.where(have, rf.stamp_ns, rf.log_ns)
    return t


def _mount(
    frames: list[RoleFrame], sinks: Mapping[str, TopicSink], statics: StaticTransforms
) -> None:
    """Turn the IMU (and its own orientation) into the body frame by the /tf_static mounting."""
    imu = next((rf for rf in frames if rf.role == "imu"), None)
    sensor = getattr(sinks.get(imu.topic), "frame_id", None) if imu is not None else None
    if imu is None or not sensor:
        return
    found = statics.rotation(sensor)
    if found is None:
        return
    q, path = found
    for rf in frames:
        own = rf.role == "attitude" and rf.topic == imu.topic
        if rf.role == "imu" or own:
            rf.frame = mount_imu(rf.frame, q, orientation=own)
            rf.conversions.append(describe_mounting(rf.topic, sensor, q, path, own))


def _no_imu(types: Mapping[str, str], inventory: Mapping[str, TopicStats] | None) -> str:
    def count(t: str) -> str:
        n = inventory[t].count if inventory and t in inventory else None
        return "" if n is None else f", {n} msgs"

    have = ", ".join(f"{t} ({norm(m)}{count(t)})" for t, m in sorted(types.items()))
    return (
        "no IMU stream: no topic of a type flightlog reads (sensor_msgs/Imu for the IMU); "
        f"the log has {have or 'no topics'}"
    )


def build_log(
    path: Path,
    fmt: str,
    sinks: Mapping[str, TopicSink],
    types: Mapping[str, str],
    plan: Plan,
    inventory: Mapping[str, TopicStats] | None = None,
    statics: StaticTransforms | None = None,
    rosout: RosoutEvents | None = None,
) -> FlightLog:
    """Pick a topic per role, convert, put every stream on one time base.

    ``types`` is every topic in the file -> message type (for messages and checks);
    ``inventory`` what the file's index says about each topic (counts, times);
    ``statics`` the log's ``/tf_static`` transforms (the IMU's mounting);
    ``rosout`` the messages of its ROS log topics (the log's events).
    """
    for role, topic in plan.overrides.items():
        _check_override(path, role, topic, types)
    meta = LogMetadata(source=str(path), format=fmt)
    frames = _choose_frames(sinks, plan, meta, path)
    if not frames:
        raise MissingStreamError(path, "imu", _no_imu(types, inventory))
    if statics is not None and statics.edges:
        _mount(frames, sinks, statics)
    for sink in sinks.values():
        sink.release()  # the frames hold copies; peak memory is values + frames, not more
    meta.time_source = _time_source(frames, plan, meta)
    times = []
    for rf in frames:  # once a frame's times are taken, its other stamps go (peak memory)
        times.append(_time_base(rf, meta.time_source, meta.warnings))
        rf.log_ns = rf.stamp_ns = _NO_TIMES
    start = min(int(t.min()) for t in times if len(t))
    log = FlightLog(metadata=meta)
    for rf, t in zip(frames, times, strict=True):
        backwards = int(np.count_nonzero(t[1:] < t[:-1]))
        df = rf.frame
        if backwards:
            order = np.argsort(t, kind="stable")
            t, df = t[order], df.iloc[order].reset_index(drop=True)
            meta.warnings.append(
                f"{rf.role}: {backwards} sample(s) of {rf.topic} were out "
                "of time order and were sorted"
            )
        rel = _seconds_since(t, start)
        df.insert(0, "t", rel)
        log.streams[rf.role] = df
        meta.topic_map[rf.role] = rf.source
        meta.conversions.extend(c for c in rf.conversions if c not in meta.conversions)
        meta.warnings.extend(rf.warnings)
    meta.start_ns = start
    header = meta.time_source == "header"
    source = "header.stamp (message time)" if header else "log (record) time"
    meta.conversions.insert(0, f"t = {source}, seconds from the first sample")
    for sink in sinks.values():
        meta.warnings.extend(sink.problems())
    if rosout is not None:
        log.events = rosout.events(start)  # those before the first sample keep t < 0
        if rosout.failed:
            meta.warnings.append(f"{rosout.failed} log message(s) could not be decoded")
    meta.extra["topics"] = _topic_table(types, sinks, inventory, meta)
    if rosout is not None:
        for topic in rosout.topics & set(meta.extra["topics"]):
            roles = meta.extra["topics"][topic]["roles"]
            if "events" not in roles:
                roles.append("events")
    return log


def _topic_table(
    types: Mapping[str, str],
    sinks: Mapping[str, TopicSink],
    inventory: Mapping[str, TopicStats] | None,
    meta: LogMetadata,
) -> dict[str, dict[str, object]]:
    """``metadata.extra["topics"]``: every topic of the file
    (see :mod:`flightlog.importers.inventory`)."""
    roles = roles_by_topic(meta.topic_map, types)
    out: dict[str, dict[str, object]] = {}
    for topic, msgtype in sorted(types.items()):
        s = (inventory or {}).get(topic) or TopicStats(topic, msgtype)
        sink = sinks.get(topic)
        if sink is not None and sink.span_ns is not None:
            s = TopicStats(topic, msgtype, s.count, *sink.span_ns)
        decoded = sink.count if sink is not None else None
        if s.count is None and sink is not None:
            s.count = sink.count + sink.failed + sink.mismatched
        out[topic] = topic_row(s, meta.start_ns, decoded, roles[topic], norm(msgtype))
    return out
