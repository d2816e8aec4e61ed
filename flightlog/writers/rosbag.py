"""ROS 1 ``.bag`` and ROS 2 bag (sqlite3 or mcap storage) writers, via rosbags.

Topics and types are those of :mod:`._ros_msgs`.  The ROS 1 bag is lz4-chunked
(``bz2`` and ``none`` available) in 64 KiB chunks so a truncated copy still
salvages; message definitions come from the Noetic typestore.  ROS 2 bags use
the Humble definitions, embed them (rosbag2 format 9) and record the role ->
topic map in ``metadata.yaml``'s ``custom_data`` (``flightlog.roles``).  A
simulated log's provenance (:mod:`flightlog.log.provenance`) goes into
``custom_data`` (``flightlog.provenance``) in a ROS 2 bag, and into one latched
``std_msgs/String`` on ``/flightlog/provenance`` in a ROS 1 bag.

rosbags refuses to write over an existing path, which suits the atomic scheme:
the bag is written under a temporary name beside the destination and renamed
into place.  A ROS 2 bag directory is staged as ``.NAME.XXXX.tmp/NAME`` so the
storage file inside is already named after the final directory.

Every other topic of the source is carried (:mod:`._carry`): unchanged when its
encoding is the bag's, re-encoded between ROS 1 and CDR by rosbags otherwise;
what cannot be is listed in one warning.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightlog.errors import OutputError
from flightlog.fileio import atomic_path, replace_folder, staging_dir
from flightlog.log import provenance
from flightlog.log.types import FlightLog
from flightlog.writers._carry import Carried, carry, merged, not_carried
from flightlog.writers._ros_msgs import (
    ROSOUT,
    Serializer,
    Topic,
    event_messages,
    own_messages,
    prepare,
    role_map,
)

PROVENANCE_KEY = "flightlog.provenance"
"""The ROS 2 bag's ``custom_data`` key of the provenance."""


def _fill(
    w: Any,
    path: Path,
    topics: list[Topic],
    ser: Serializer,
    connect: Callable[[str, str, str, str], object],
    error: type[Exception],
    extra: Carried,
    events: tuple[str, list[tuple[int, bytes]]],
    first: Callable[[], None] | None = None,
) -> None:
    """Open rosbags writer ``w``, add ``connect(topic, type, msgdef, digest)`` per topic
    (flightlog's, its events on /rosout, the carried ones), call ``first()`` (messages that
    come before all others), write every message in time order, close; on any failure
    abort (the caller removes the staging file)."""
    try:
        w.open()
        conns = []
        for tp in topics:
            text, digest = ser.msgdef(tp.msgtype)
            conns.append(connect(tp.name, tp.msgtype, text, digest))
        if events[1]:
            text, digest = ser.msgdef(events[0])
            conns.append(connect(ROSOUT, events[0], text, digest))
        for rt in extra.topics:
            conns.append(connect(rt.topic, rt.msgtype, rt.schema.decode(), rt.digest))
        if first is not None:
            first()
        for tn, k, data in merged(own_messages(topics, ser), events[1], extra, len(topics)):
            w.write(conns[k], tn, data)
        w.close()
    except error as err:
        w.abort()
        raise OutputError(path, f"cannot write the bag: {err}") from err
    except BaseException:
        w.abort()  # close the file; the staging area is removed by the caller
        raise


@dataclass(frozen=True)
class Ros1BagWriter:
    """ROS 1 bag (format 2.0); ``compression`` is ``lz4``, ``bz2`` or ``none``."""

    compression: str = "lz4"
    chunk_size: int = 64 * 1024
    name: str = "bag"

    def write(self, log: FlightLog, path: Path) -> Path:
        """Write ``log`` to ``path`` atomically; return ``path``."""
        from rosbags.rosbag1 import Writer, WriterError

        topics, notes = prepare(log, path)
        ser = Serializer(ros1=True)
        ev_type, events, ev_notes = event_messages(log, ser)
        taken = {tp.name for tp in topics} | ({ROSOUT} if events else set())
        if log.metadata.extra.get(provenance.KEY):
            taken.add(provenance.ROS_TOPIC)  # written afresh below, never carried twice
        with ExitStack() as stack:
            extra = carry(log, "ros1", taken, stack)
            tmp = stack.enter_context(atomic_path(path))
            tmp.unlink()  # rosbags creates the file itself
            w = Writer(tmp)
            if self.compression != "none":
                w.set_compression(Writer.CompressionFormat[self.compression.upper()])
            w.chunk_threshold = self.chunk_size

            def connect(name: str, msgtype: str, text: str, md5: str) -> object:
                return w.add_connection(name, msgtype, msgdef=text, md5sum=md5)

            def first() -> None:  # the provenance: a latched String at the first stamp
                prov = log.metadata.extra.get(provenance.KEY)
                if not prov:
                    return
                kind = "std_msgs/msg/String"
                text, md5 = ser.msgdef(kind)
                conn = w.add_connection(
                    provenance.ROS_TOPIC, kind, msgdef=text, md5sum=md5, latching=1
                )
                t0 = min(int(tp.t_ns[0]) for tp in topics)
                w.write(conn, t0, ser.text(provenance.encode(prov)))

            _fill(w, path, topics, ser, connect, WriterError, extra, (ev_type, events), first)
        not_carried(path, notes + ev_notes + extra.notes)
        return path


@dataclass(frozen=True)
class Ros2BagWriter:
    """ROS 2 bag directory, ``storage`` ``sqlite3`` or ``mcap``; ``force`` replaces an old one."""

    storage: str = "sqlite3"
    force: bool = False
    name: str = "ros2bag"
    compression: str = "none"
    """``none`` (default, like ``ros2 bag record``), or ``zstd``: each message
    compressed (rosbag2's ``message`` mode), which ROS 2 tools and rosbags read
    transparently; about 3 times smaller, but reading decompresses message by
    message, about 10 times slower (``benchmarks/bench_import.py``)."""

    def write(self, log: FlightLog, path: Path) -> Path:
        """Write ``log`` as the bag directory ``path`` atomically; return ``path``."""
        from rosbags.rosbag2 import (
            CompressionFormat,
            CompressionMode,
            StoragePlugin,
            Writer,
            WriterError,
        )

        if path.exists() and (not path.is_dir() or any(path.iterdir())) and not self.force:
            raise OutputError(path, "exists and is not empty (use --force to replace it)")
        topics, notes = prepare(log, path)
        ser = Serializer(ros1=False)
        ev_type, events, ev_notes = event_messages(log, ser)
        notes += ev_notes
        plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
        taken = {tp.name for tp in topics} | ({ROSOUT} if events else set())
        with ExitStack() as stack, staging_dir(path) as stage:
            extra = carry(log, "ros2", taken, stack)
            bag = stage / path.name
            w = Writer(bag, version=Writer.VERSION_LATEST, storage_plugin=plugin)
            w.set_custom_data("flightlog.roles", json.dumps(role_map(topics)))
            prov = log.metadata.extra.get(provenance.KEY)
            if prov:
                w.set_custom_data(PROVENANCE_KEY, provenance.encode(prov))
            if self.compression == "zstd":
                w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)

            def connect(name: str, msgtype: str, text: str, digest: str) -> object:
                return w.add_connection(name, msgtype, msgdef=text, rihs01=digest)

            _fill(w, path, topics, ser, connect, WriterError, extra, (ev_type, events))
            replace_folder(bag, path)
        not_carried(path, notes + extra.notes)
        return path


ROS1_WRITER = Ros1BagWriter()
ROS2_SQLITE_WRITER = Ros2BagWriter("sqlite3")
ROS2_MCAP_WRITER = Ros2BagWriter("mcap", name="ros2bag-mcap")
ROS2_SQLITE_ZSTD_WRITER = Ros2BagWriter("sqlite3", name="ros2bag-zstd", compression="zstd")
ROS2_MCAP_ZSTD_WRITER = Ros2BagWriter("mcap", name="ros2bag-mcap-zstd", compression="zstd")
