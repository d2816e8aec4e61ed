"""A FlightLog as ROS topics: which message carries which stream, serialized lazily.

The topics every ROS-based writer (MCAP, ROS 1 bag, ROS 2 bag) writes, and
that :mod:`flightlog.importers` reads back into the same roles:

============  =====================================  ==================================
topic         type                                   content
============  =====================================  ==================================
/imu          sensor_msgs/msg/Imu                    acc, gyro; orientation zero with
                                                     ``orientation_covariance[0] = -1``
                                                     ("no orientation", REP-145)
/attitude     geometry_msgs/msg/QuaternionStamped    q (frame ``world``, ENU)
/altitude     nav_msgs/msg/Odometry                  ``pose.position.z = z``,
                                                     ``twist.linear.z = z_dot`` (NaN when
                                                     absent); zero orientation, so the
                                                     twist is world-aligned
/pilot        geometry_msgs/msg/PoseStamped          q_usr in orientation (zero when
                                                     absent), z_usr in position.z (NaN)
/controller,  std_msgs/msg/Float64MultiArray         one message per row; the column
/truth                                               names joined by commas in
                                                     ``layout.dim[0].label``
/rosout       rcl_interfaces/msg/Log (ROS 2),        the log's events (mode changes,
              rosgraph_msgs/msg/Log (ROS 1)          messages; :mod:`flightlog.
                                                     importers._rosout`)
============  =====================================  ==================================

Odometry rather than sensor_msgs/Range for altitude: Range is float32 and has
no rate, so ``z`` would not round-trip and ``z_dot`` would be lost.  Header
stamps equal the log (record) time ``start_ns + round(t * 1e9)``.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.errors import OutputError
from flightlog.fileio import ensure_not_input
from flightlog.log.types import FlightLog

I64 = npt.NDArray[np.int64]
IMU_COLS = ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
BATCH = 8192


@dataclass
class Topic:
    """One output topic: name, rosbags type name, row times [ns] and the rows' payloads."""

    name: str
    msgtype: str
    role: str
    t_ns: I64
    frame: pd.DataFrame


def topics_of(log: FlightLog) -> tuple[list[Topic], list[str]]:
    """The topics to write for ``log`` and warnings about columns that have no place."""
    warn: list[str] = []
    out: list[Topic] = []
    for role, df in log.streams.items():
        if not len(df):
            continue
        df = df.sort_values("t", kind="stable").reset_index(drop=True)
        t_ns = log.metadata.start_ns + np.round(df["t"].to_numpy(np.float64) * 1e9).astype(np.int64)
        known = {
            "imu": IMU_COLS,
            "attitude": ["q_w", "q_x", "q_y", "q_z"],
            "altitude": ["z", "z_dot"],
            "pilot": ["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"],
        }.get(role)
        if known is not None:
            extra = [c for c in df.columns if c != "t" and c not in known]
            if extra:
                warn.append(f"{role} column(s) {', '.join(extra)} (no field in the ROS message)")
        typ = {
            "imu": "sensor_msgs/msg/Imu",
            "attitude": "geometry_msgs/msg/QuaternionStamped",
            "altitude": "nav_msgs/msg/Odometry",
            "pilot": "geometry_msgs/msg/PoseStamped",
        }.get(role, "std_msgs/msg/Float64MultiArray")
        out.append(Topic(f"/{role}", typ, role, t_ns, df))
    return out, warn


def merged_order(topics: list[Topic]) -> tuple[npt.NDArray[np.intp], I64]:
    """Topic index and time [ns] of every message, in time order (ties: topic order)."""
    if not topics:
        return np.zeros(0, np.intp), np.zeros(0, np.int64)
    which = np.concatenate([np.full(len(tp.t_ns), i, np.intp) for i, tp in enumerate(topics)])
    t = np.concatenate([tp.t_ns for tp in topics])
    order = np.lexsort((which, t))
    return which[order], t[order]


# ---- serialization ---------------------------------------------------------------


def _imu_blob(
    t_ns: I64, rows: npt.NDArray[np.float64], seq0: int, ros1: bool, frame: bytes
) -> list[bytes]:
    """Standard sensor_msgs/Imu payloads for ``rows`` (n, 6: acc, gyro), vectorised.

    Same bytes as rosbags' serializer (tested); see :mod:`flightlog.importers.ros.fixedblock`
    for the layout and why it is worth it.
    """
    n = len(t_ns)
    sec, nsec = np.divmod(t_ns, 1_000_000_000)
    d = np.zeros((n, 37))
    d[:, 4] = -1.0  # orientation_covariance[0]: no orientation
    d[:, 13:16] = rows[:, 3:6]
    d[:, 25:28] = rows[:, 0:3]
    if ros1:
        off = 16 + len(frame)
        a = np.zeros((n, off + 296), np.uint8)
        a[:, 0:4] = np.arange(seq0, seq0 + n, dtype="<u4").view(np.uint8).reshape(n, 4)
        a[:, 4:8] = sec.astype("<u4").view(np.uint8).reshape(n, 4)
        strlen = len(frame)
    else:
        strlen = len(frame) + 1
        off = 4 + (12 + strlen + 7) // 8 * 8
        a = np.zeros((n, off + 296), np.uint8)
        a[:, 1] = 1  # CDR little-endian encapsulation
        a[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    a[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    a[:, 12:16] = np.frombuffer(np.uint32(strlen).astype("<u4").tobytes(), np.uint8)
    a[:, 16 : 16 + len(frame)] = np.frombuffer(frame, np.uint8)
    a[:, off:] = d.astype("<f8").view(np.uint8).reshape(n, 296)
    blob = a.tobytes()
    width = a.shape[1]
    return [blob[i * width : (i + 1) * width] for i in range(n)]


class Serializer:
    """Builds message objects with a rosbags typestore and serializes them (CDR or ROS 1)."""

    def __init__(self, ros1: bool) -> None:
        from rosbags.typesys import Stores, get_typestore

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        self.T = self.store.types

    def msgdef(self, msgtype: str) -> tuple[str, str]:
        """(definition text, hash: MD5 for ROS 1, RIHS01 for ROS 2)."""
        if self.ros1:
            text, md5 = self.store.generate_msgdef(msgtype, ros_version=1)
            return text, md5
        text, _ = self.store.generate_msgdef(msgtype, ros_version=2)
        return text, self.store.hash_rihs01(msgtype)

    def _header(self, t_ns: int, frame: str, seq: int) -> Any:
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        stamp = self.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        if self.ros1:
            return self.T["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame)
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def _quat(self, w: float, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def _pose(self, q: tuple[float, float, float, float], z: float) -> Any:
        point = self.T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=z)
        return self.T["geometry_msgs/msg/Pose"](position=point, orientation=self._quat(*q))

    def _message(self, topic: Topic, i: int, t_ns: int, row: dict[str, float]) -> Any:
        T, nan = self.T, float("nan")
        if topic.role == "attitude":
            return T[topic.msgtype](
                header=self._header(t_ns, "world", i),
                quaternion=self._quat(row["q_w"], row["q_x"], row["q_y"], row["q_z"]),
            )
        if topic.role == "altitude":
            vec = T["geometry_msgs/msg/Vector3"]
            twist = T["geometry_msgs/msg/Twist"](
                linear=vec(x=0.0, y=0.0, z=row.get("z_dot", nan)), angular=vec(x=0.0, y=0.0, z=0.0)
            )
            return T[topic.msgtype](
                header=self._header(t_ns, "world", i),
                child_frame_id="",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=self._pose((0.0, 0.0, 0.0, 0.0), row["z"]), covariance=np.zeros(36)
                ),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=twist, covariance=np.zeros(36)
                ),
            )
        if topic.role == "pilot":
            g = row.get
            q = (g("q_usr_w", nan), g("q_usr_x", nan), g("q_usr_y", nan), g("q_usr_z", nan))
            if not np.all(np.isfinite(q)):
                q = (0.0, 0.0, 0.0, 0.0)
            return T[topic.msgtype](
                header=self._header(t_ns, "world", i), pose=self._pose(q, g("z_usr", nan))
            )
        cols = [c for c in topic.frame.columns if c != "t"]
        dim = T["std_msgs/msg/MultiArrayDimension"](
            label=",".join(cols), size=len(cols), stride=len(cols)
        )
        layout = T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0)
        return T[topic.msgtype](layout=layout, data=np.array([row[c] for c in cols], np.float64))

    def text(self, data: str) -> bytes:
        """A ``std_msgs/msg/String`` payload (the ROS 1 bag's provenance message)."""
        msg = self.T["std_msgs/msg/String"](data=data)
        ser = self.store.serialize_ros1 if self.ros1 else self.store.serialize_cdr
        return bytes(ser(msg, "std_msgs/msg/String"))

    def payloads(self, topic: Topic) -> Iterator[bytes]:
        """Serialized messages of ``topic``, one per row, in row order."""
        df = topic.frame
        if topic.role == "imu":
            rows = df[IMU_COLS].to_numpy(np.float64)
            for s in range(0, len(df), BATCH):
                yield from _imu_blob(
                    topic.t_ns[s : s + BATCH], rows[s : s + BATCH], s, self.ros1, b"base_link"
                )
            return
        ser = self.store.serialize_ros1 if self.ros1 else self.store.serialize_cdr
        cols = [c for c in df.columns if c != "t"]
        values = df[cols].to_numpy(np.float64)
        for i in range(len(df)):
            row = dict(zip(cols, values[i].tolist(), strict=True))
            yield bytes(ser(self._message(topic, i, int(topic.t_ns[i]), row), topic.msgtype))


def role_map(topics: list[Topic]) -> dict[str, str]:
    """role -> topic, embedded in the output so the importer picks the same topics back."""
    return {tp.role: tp.name for tp in topics}


def prepare(log: FlightLog, path: Path) -> tuple[list[Topic], list[str]]:
    """Topics of ``log`` for writing to ``path`` and notes on what has no place in them;
    refuses the input path and pre-epoch times."""
    if log.metadata.source:
        ensure_not_input(path, [Path(log.metadata.source)])
    topics, notes = topics_of(log)
    if not topics:
        raise OutputError(path, "the log has no samples to write")
    first = min(int(tp.t_ns[0]) for tp in topics)
    if first < 0:
        raise OutputError(
            path, f"sample times before the Unix epoch ({first} ns) cannot be stamped"
        )
    return topics, notes


def own_messages(topics: list[Topic], ser: Serializer) -> Iterator[tuple[int, int, bytes]]:
    """``(log_ns, topic index, payload)`` of every row of ``topics``, in time order."""
    which, t_ns = merged_order(topics)
    gens = [ser.payloads(tp) for tp in topics]
    for k, tn in zip(which.tolist(), t_ns.tolist(), strict=True):
        yield tn, k, next(gens[k])


ROSOUT = "/rosout"
"""Where the log's events go (and come back from): ROS's own log topic."""


def event_messages(
    log: FlightLog, ser: Serializer
) -> tuple[str, list[tuple[int, bytes]], list[str]]:
    """The log's events as ROS log messages: (type, [(log_ns, payload)], notes).

    Encoding in :mod:`flightlog.importers.ros.rosout` (node ``flightlog``; ``function`` the
    event's kind; ``line`` its code plus one, 0 for none).
    """
    from flightlog.importers.ros.rosout import WRITER_NODE, syslog_to_ros

    msgtype = "rosgraph_msgs/msg/Log" if ser.ros1 else "rcl_interfaces/msg/Log"
    out: list[tuple[int, bytes]] = []
    early = 0
    serialize = ser.store.serialize_ros1 if ser.ros1 else ser.store.serialize_cdr
    for i, e in enumerate(log.events):
        t_ns = log.metadata.start_ns + round(e.t * 1e9)
        if t_ns < 0:
            early += 1
            continue
        fields: dict[str, Any] = {
            "level": syslog_to_ros(e.code if e.kind == "message" else None, ser.ros1),
            "name": WRITER_NODE,
            "msg": e.text,
            "file": "",
            "function": e.kind,
            "line": 0 if e.code is None else int(e.code) + 1,
        }
        if ser.ros1:
            msg = ser.T[msgtype](header=ser._header(t_ns, "", i), topics=[], **fields)
        else:
            sec, nsec = divmod(t_ns, 1_000_000_000)
            stamp = ser.T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
            msg = ser.T[msgtype](stamp=stamp, **fields)
        out.append((t_ns, bytes(serialize(msg, msgtype))))
    out.sort(key=lambda m: m[0])
    notes = (
        [f"{early} event(s) before the Unix epoch (the log's start is unknown)"] if early else []
    )
    return msgtype, out, notes
