"""Every topic of a file, read or not: type, message count, time span, the roles it feeds.

``flightlog info`` shows the whole file, like ``ros2 bag info`` or ``mcap info``.
Counts come from the file's own index or metadata (rosbags' connection counts,
the MCAP scan, pyulog's data sets), so they equal what the format's library
reports; the time span of a topic flightlog did not decode comes from the index
where the format has one cheaply (ROS 1 index entries, the sqlite3 ``messages``
table, the MCAP scan) and is ``None`` otherwise.  The table is stored JSON-ready
in ``metadata.extra["topics"]``: topic -> ``type, messages, decoded, t_first,
t_last, rate_hz, roles``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from flightlog.log.types import mean_rate


@dataclass
class TopicStats:
    """What a file's index says about one topic (times in ns on the file's clock)."""

    topic: str
    msgtype: str
    count: int | None = None
    first_ns: int | None = None
    last_ns: int | None = None

    def merge(self, other: TopicStats) -> None:
        """Add another connection of the same topic."""
        if other.count is not None:
            self.count = (self.count or 0) + other.count
        for name, pick in (("first_ns", min), ("last_ns", max)):
            a, b = getattr(self, name), getattr(other, name)
            setattr(self, name, b if a is None else a if b is None else pick(a, b))


def collect(stats: Iterable[TopicStats]) -> dict[str, TopicStats]:
    """One entry per topic (several connections of a topic are summed)."""
    out: dict[str, TopicStats] = {}
    for s in stats:
        if s.topic in out:
            out[s.topic].merge(s)
        else:
            out[s.topic] = TopicStats(s.topic, s.msgtype, s.count, s.first_ns, s.last_ns)
    return out


def topic_row(
    s: TopicStats, start_ns: int, decoded: int | None, roles: list[str], type_name: str
) -> dict[str, Any]:
    """The JSON-ready row of one topic; times in s from the log's ``start_ns``."""
    first = None if s.first_ns is None else (s.first_ns - start_ns) * 1e-9
    last = None if s.last_ns is None else (s.last_ns - start_ns) * 1e-9
    rate = mean_rate(s.count, first, last)
    return {
        "type": type_name,
        "messages": s.count,
        "decoded": decoded,
        "t_first": first,
        "t_last": last,
        "rate_hz": rate,
        "roles": roles,
    }


def roles_by_topic(topic_map: Mapping[str, str], topics: Iterable[str]) -> dict[str, list[str]]:
    """topic -> the roles whose source (``"TOPIC (type)"`` or ``"TOPIC orientation ..."``)
    names it."""
    out: dict[str, list[str]] = {t: [] for t in topics}
    for role, source in topic_map.items():
        name = source.split(" ", 1)[0]
        if name in out:
            out[name].append(role)
    return out
