"""From per-topic sinks to a :class:`~flightlog.types.FlightLog`: roles, time base, metadata.

Which topic feeds which role, in order of precedence: ``--topic ROLE=TOPIC``;
the ``[topics]`` table of a ``--mapping`` TOML file; the role map a flightlog
writer embedded in the file; detection by message type (:mod:`._ros`).  When
several topics could feed a role, dedicated types win (QuaternionStamped, then
poses, then Odometry for attitude; Odometry, then Range for altitude), then
the topic with most messages; the IMU's own orientation is the last resort for
attitude.  A candidate without one usable sample (e.g. all-zero quaternions)
gives way to the next.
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
from flightlog.importers._frames import RoleFrame, role_frame
from flightlog.importers._ros import ALLOWED_ROLES, NO_STAMP, JoyMapping, auto_roles, kind_of
from flightlog.importers._ros import normalize_type as norm
from flightlog.importers._streams import TopicSink
from flightlog.types import ROLES, FlightLog, LogMetadata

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
    time_source: str = "log"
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
    if options.time_source not in ("log", "header"):
        raise LogFormatError(
            path, f"time source must be 'log' or 'header', not {options.time_source!r}"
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


def _time_base(rf: RoleFrame, plan: Plan, warn: list[str]) -> np.ndarray:
    """Per-row time [ns] from the chosen source, sorted into order (with a warning)."""
    t = rf.log_ns
    if plan.time_source == "header":
        have = rf.stamp_ns != NO_STAMP
        if not have.any():
            warn.append(f"{rf.role}: {rf.topic} has no header stamps; log time used")
        elif not (rf.stamp_ns[have] != 0).any():
            warn.append(f"{rf.role}: every header stamp of {rf.topic} is zero; log time used")
        else:
            t = np.where(have, rf.stamp_ns, rf.log_ns)
    return t


def build_log(
    path: Path,
    fmt: str,
    sinks: Mapping[str, TopicSink],
    types: Mapping[str, str],
    plan: Plan,
) -> FlightLog:
    """Pick a topic per role, convert, put every stream on one time base.

    ``types`` is every topic in the file -> message type (for messages and checks).
    """
    for role, topic in plan.overrides.items():
        _check_override(path, role, topic, types)
    meta = LogMetadata(source=str(path), format=fmt, time_source=plan.time_source)
    frames: list[RoleFrame] = []
    imu_sink: TopicSink | None = None
    for role in ROLES:
        cands = _ranked(role, sinks, plan)
        fallback = imu_sink if role == "attitude" and role not in plan.overrides else None
        if fallback is not None:
            cands.append(fallback)
        for sink in cands:
            rf = role_frame(role, sink, plan.joy)
            if rf is not None:
                frames.append(rf)
                if role == "imu":
                    imu_sink = sink
                others = [
                    c.topic
                    for c in cands
                    if c is not sink and c is not fallback and role_frame(role, c, plan.joy)
                ]
                chosen = role in plan.overrides or plan.embedded.get(role) == sink.topic
                if others and not chosen:  # the writer's embedded role map is no ambiguity
                    meta.warnings.append(
                        f"{role}: using {sink.topic}; also found {', '.join(others)} "
                        f"(choose with --topic {role}=TOPIC)"
                    )
                break
            if role in plan.overrides:
                raise MissingStreamError(path, role, f"topic {sink.topic!r} has no usable sample")
    if not frames:
        have = ", ".join(f"{t} ({norm(m)})" for t, m in sorted(types.items())) or "no topics"
        raise MissingStreamError(path, "imu", f"no supported stream found (the log has {have})")
    for sink in sinks.values():
        sink.release()  # the frames hold copies; peak memory is values + frames, not more
    times = [_time_base(rf, plan, meta.warnings) for rf in frames]
    start = min(int(t.min()) for t in times if len(t))
    log = FlightLog(metadata=meta)
    for rf, t in zip(frames, times, strict=True):
        backwards = int(np.sum(np.diff(t) < 0))
        df = rf.frame
        if backwards:
            order = np.argsort(t, kind="stable")
            t, df = t[order], df.iloc[order].reset_index(drop=True)
            meta.warnings.append(
                f"{rf.role}: {backwards} sample(s) of {rf.topic} were out "
                "of time order and were sorted"
            )
        rel = (t - start).astype(np.float64)
        rel *= 1e-9
        df.insert(0, "t", rel)
        log.streams[rf.role] = df
        meta.topic_map[rf.role] = rf.source
        meta.conversions.extend(c for c in rf.conversions if c not in meta.conversions)
        meta.warnings.extend(rf.warnings)
    meta.start_ns = start
    source = "header.stamp (message time)" if plan.time_source == "header" else "log (record) time"
    meta.conversions.insert(0, f"t = {source}, seconds from the first sample")
    for sink in sinks.values():
        meta.warnings.extend(sink.problems())
    meta.extra["topics"] = {
        t: {"type": norm(m), "messages": sinks[t].count if t in sinks else None}
        for t, m in sorted(types.items())
    }
    return log
