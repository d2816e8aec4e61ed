"""``/rosout`` messages as the log's events, and the log's events as ``/rosout`` messages.

A ROS log's text messages (``rosgraph_msgs/Log`` in ROS 1, ``rcl_interfaces/Log`` in
ROS 2, usually on ``/rosout``) are what a ULog's logged messages and a DataFlash log's
``MSG`` records are: they become :attr:`flightlog.log.types.FlightLog.events`
(``kind="message"``, the text prefixed by the node's name, ``code`` the syslog
severity).  flightlog's writers write every event back the same way, so events
survive a ``convert``: a message as itself, a mode change (``kind="mode"``) as a
message from node ``flightlog`` whose ``function`` is ``mode`` and whose ``line``
is the mode number plus one (0: no number).

Severities: ROS 2 levels 10/20/30/40/50 and ROS 1 levels 1/2/4/8/16 (debug, info,
warn, error, fatal) are syslog 7/6/4/3/2.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from flightlog.importers.ros.decode import normalize_type
from flightlog.log.types import LogEvent

LOG_TYPES = ("rosgraph_msgs/Log", "rcl_interfaces/Log")
ROS2_TO_SYSLOG = {10: 7, 20: 6, 30: 4, 40: 3, 50: 2}
ROS1_TO_SYSLOG = {1: 7, 2: 6, 4: 4, 8: 3, 16: 2}
WRITER_NODE = "flightlog"


def is_log(msgtype: str) -> bool:
    """A ROS log message type (any spelling)."""
    return normalize_type(msgtype) in LOG_TYPES


def syslog_to_ros(code: int | None, ros1: bool) -> int:
    """A syslog severity as the ROS level (info when unknown)."""
    c = 6 if code is None else code
    level = 1 if c >= 7 else 2 if c >= 5 else 4 if c == 4 else 8 if c == 3 else 16
    return level if ros1 else {1: 10, 2: 20, 4: 30, 8: 40, 16: 50}[level]


@dataclass
class RosoutEvents:
    """The events found in a log's ROS log topics, with their log times [ns]."""

    found: list[tuple[int, LogEvent]] = field(default_factory=list)
    topics: set[str] = field(default_factory=set)
    failed: int = 0

    def handler(self, topic: str, decode: Callable[[bytes], Any]) -> Callable[[int, bytes], None]:
        """``handler(log_ns, raw)`` collecting the messages of ``topic``."""
        self.topics.add(topic)

        def handle(log_ns: int, raw: bytes) -> None:
            try:
                self.found.append((log_ns, _event(decode(raw))))
            except Exception:  # a damaged message: counted, not fatal
                self.failed += 1

        return handle

    def events(self, start_ns: int) -> list[LogEvent]:
        """The events on the log's clock (seconds from ``start_ns``), in time order."""
        out = [
            LogEvent((ns - start_ns) * 1e-9, e.kind, e.text, e.code)
            for ns, e in sorted(self.found, key=lambda x: x[0])
        ]
        return out


def _event(m: Any) -> LogEvent:
    level = int(m.level)
    name, text = str(m.name), str(m.msg)
    if name == WRITER_NODE and str(m.function) == "mode":
        line = int(m.line)
        return LogEvent(0.0, "mode", text, line - 1 if line else None)
    ros1 = level in ROS1_TO_SYSLOG and level not in ROS2_TO_SYSLOG
    code = (ROS1_TO_SYSLOG if ros1 else ROS2_TO_SYSLOG).get(level)
    if name == WRITER_NODE:
        return LogEvent(0.0, "message", text, int(m.line) - 1 if int(m.line) else code)
    return LogEvent(0.0, "message", f"[{name.lstrip('/')}] {text}" if name else text, code)
