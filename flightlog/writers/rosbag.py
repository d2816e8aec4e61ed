"""ROS 1 ``.bag`` and ROS 2 bag (sqlite3 or mcap storage) writers, via rosbags.

Topics and types are those of :mod:`._ros_msgs`.  The ROS 1 bag is lz4-chunked
(``bz2`` and ``none`` available) in 64 KiB chunks so a truncated copy still
salvages; message definitions come from the Noetic typestore.  ROS 2 bags use
the Humble definitions, embed them (rosbag2 format 9) and record the role ->
topic map in ``metadata.yaml``'s ``custom_data`` (``flightlog.roles``).

rosbags refuses to write over an existing path, which suits the atomic scheme:
the bag is written under a temporary name beside the destination and renamed
into place.  A ROS 2 bag directory is staged as ``.NAME.XXXX.tmp/NAME`` so the
storage file inside is already named after the final directory.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flightlog.errors import OutputError
from flightlog.fileio import atomic_path, replace_folder, staging_dir
from flightlog.types import FlightLog
from flightlog.writers._ros_msgs import Serializer, Topic, merged_order, prepare, role_map


def _write_messages(
    topics: list[Topic], ser: Serializer, conns: Sequence[object], write: Callable[..., None]
) -> None:
    """All rows of ``topics`` in time order through ``write(conn, t_ns, payload)``."""
    which, t_ns = merged_order(topics)
    gens = [ser.payloads(tp) for tp in topics]
    for k, tn in zip(which.tolist(), t_ns.tolist(), strict=True):
        write(conns[k], tn, next(gens[k]))


def _fill(
    w: Any,
    path: Path,
    topics: list[Topic],
    ser: Serializer,
    connect: Callable[[Topic, str, str], object],
    error: type[Exception],
) -> None:
    """Open rosbags writer ``w``, add ``connect(topic, msgdef, digest)`` per topic, write
    every message, close; on any failure abort (the caller removes the staging file)."""
    try:
        w.open()
        conns = []
        for tp in topics:
            text, digest = ser.msgdef(tp.msgtype)
            conns.append(connect(tp, text, digest))
        _write_messages(topics, ser, conns, w.write)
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

        topics = prepare(log, path)
        ser = Serializer(ros1=True)
        with atomic_path(path) as tmp:
            tmp.unlink()  # rosbags creates the file itself
            w = Writer(tmp)
            if self.compression != "none":
                w.set_compression(Writer.CompressionFormat[self.compression.upper()])
            w.chunk_threshold = self.chunk_size

            def connect(tp: Topic, text: str, md5: str) -> object:
                return w.add_connection(tp.name, tp.msgtype, msgdef=text, md5sum=md5)

            _fill(w, path, topics, ser, connect, WriterError)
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
        topics = prepare(log, path)
        ser = Serializer(ros1=False)
        plugin = StoragePlugin.MCAP if self.storage == "mcap" else StoragePlugin.SQLITE3
        with staging_dir(path) as stage:
            bag = stage / path.name
            w = Writer(bag, version=Writer.VERSION_LATEST, storage_plugin=plugin)
            w.set_custom_data("flightlog.roles", json.dumps(role_map(topics)))
            if self.compression == "zstd":
                w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)

            def connect(tp: Topic, text: str, digest: str) -> object:
                return w.add_connection(tp.name, tp.msgtype, msgdef=text, rihs01=digest)

            _fill(w, path, topics, ser, connect, WriterError)
            replace_folder(bag, path)
        return path


ROS1_WRITER = Ros1BagWriter()
ROS2_SQLITE_WRITER = Ros2BagWriter("sqlite3")
ROS2_MCAP_WRITER = Ros2BagWriter("mcap", name="ros2bag-mcap")
ROS2_SQLITE_ZSTD_WRITER = Ros2BagWriter("sqlite3", name="ros2bag-zstd", compression="zstd")
ROS2_MCAP_ZSTD_WRITER = Ros2BagWriter("mcap", name="ros2bag-mcap-zstd", compression="zstd")
