"""Topic -> sink handlers for one bag import, shared by the rosbags reader (:mod:`.bags`)
and the salvage reader of damaged ROS 1 bags (:mod:`.bag1_salvage`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from flightlog.importers.assemble import Plan
from flightlog.importers.ros.decode import TRACE_PREFIX, kind_of
from flightlog.importers.ros.fixedblock import FastDecode
from flightlog.importers.ros.rosout import RosoutEvents, is_log
from flightlog.importers.ros.tf import StaticTransforms, is_tf_static
from flightlog.importers.streams import TopicSink, raw_handler

BAG1_MAGIC = b"#ROSBAG V2.0\n"
"""The first bytes of a ROS 1 bag."""


class Wiring:
    """Topic -> sink handlers for one bag import (shared with the salvage reader)."""

    def __init__(self, plan: Plan) -> None:
        self.plan = plan
        self.sinks: dict[str, TopicSink] = {}
        self.types: dict[str, str] = {}
        self.statics = StaticTransforms()
        self.rosout = RosoutEvents()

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
        if topic.startswith(TRACE_PREFIX):  # a Trace beside its log: not a stream
            return None
        if is_tf_static(topic, msgtype):
            handle: Callable[[int, bytes], None] = self.statics.handler(decode)
            return handle
        if is_log(msgtype):
            return self.rosout.handler(topic, decode)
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
