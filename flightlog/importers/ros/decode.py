"""ROS message types -> canonical rows: the decode layer shared by MCAP and bag importers.

Every supported message type has a *kind* with a fixed tuple of float64 columns
(:data:`KIND_COLUMNS`); :func:`extract` turns one decoded message into a row of
them.  Messages decoded by rosbags (ROS 1 and ROS 2), mcap-ros2-support,
protobuf (Foxglove schemas) or JSON all expose the ROS field names as
attributes, so one extractor per kind serves every format.

Kinds and what they can feed (``AUTO_ROLES``: found by type; ``ALLOWED_ROLES``:
when the user names the topic with ``--topic ROLE=TOPIC``):

===========  ===============================================  ==================
kind         message types                                    columns
===========  ===============================================  ==================
imu          sensor_msgs/Imu                                  acc, gyro, q, q_ok
quat         geometry_msgs/QuaternionStamped                  q, z (NaN)
pose         geometry_msgs/PoseStamped, PoseWithCovariance-   q, z (position.z)
             Stamped, foxglove.PoseInFrame,
             foxglove.FrameTransform
odom         nav_msgs/Odometry                                q, z, twist v (body)
range        sensor_msgs/Range                                range, min, max
joy          sensor_msgs/Joy                                  q_usr, z_usr (mapped)
scalar       std_msgs/Float32, Float64                        value
array        std_msgs/Float64MultiArray, Float32MultiArray    one per label
===========  ===============================================  ==================

ROS quaternions are ``(x, y, z, w)``; rows hold them scalar first ``(w, x, y, z)``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

NO_STAMP = np.iinfo(np.int64).min
"""Header-stamp placeholder for messages without a header [ns]."""

NAN = float("nan")
Q_COLS = ("q_w", "q_x", "q_y", "q_z")

KIND_COLUMNS: dict[str, tuple[str, ...]] = {
    "imu": ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z", *Q_COLS, "q_ok"),
    "quat": (*Q_COLS, "z"),
    "pose": (*Q_COLS, "z"),
    "odom": (*Q_COLS, "z", "v_x", "v_y", "v_z"),
    "range": ("range", "min_range", "max_range"),
    "joy": ("q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"),
    "scalar": ("value",),
    "array": (),  # columns from the layout label of the first message
}

TYPE_KINDS: dict[str, str] = {
    "sensor_msgs/Imu": "imu",
    "geometry_msgs/QuaternionStamped": "quat",
    "geometry_msgs/PoseStamped": "pose",
    "geometry_msgs/PoseWithCovarianceStamped": "pose",
    "foxglove/PoseInFrame": "pose",
    "foxglove/FrameTransform": "pose",
    "nav_msgs/Odometry": "odom",
    "sensor_msgs/Range": "range",
    "sensor_msgs/Joy": "joy",
    "std_msgs/Float32": "scalar",
    "std_msgs/Float64": "scalar",
    "std_msgs/Float64MultiArray": "array",
    "std_msgs/Float32MultiArray": "array",
}

AUTO_ROLES: dict[str, tuple[str, ...]] = {
    "imu": ("imu",),
    "quat": ("attitude",),
    "pose": ("attitude",),
    "odom": ("attitude", "altitude"),
    "range": ("altitude",),
    "joy": ("pilot",),
    "scalar": (),
    "array": (),  # by topic name: /controller, /truth
}

ALLOWED_ROLES: dict[str, tuple[str, ...]] = {
    "imu": ("imu", "attitude"),
    "quat": ("attitude", "pilot"),
    "pose": ("attitude", "altitude", "pilot"),
    "odom": ("attitude", "altitude"),
    "range": ("altitude",),
    "joy": ("pilot",),
    "scalar": ("altitude", "pilot"),
    "array": ("controller", "truth"),
}

PILOT_NAME = re.compile(r"pilot|setpoint|reference|goal|target|cmd|command|(^|[/_])ref($|[/_])")
"""A pose-like topic named like this is a pilot reference, not the vehicle's attitude."""


def normalize_type(name: str) -> str:
    """``sensor_msgs/msg/Imu``, ``sensor_msgs.msg.Imu``, ... -> ``sensor_msgs/Imu``."""
    parts = [p for p in re.split(r"[/.]", name) if p]
    if len(parts) == 3 and parts[1] == "msg":
        parts = [parts[0], parts[2]]
    return "/".join(parts)


TRACE_PREFIX = "/flightlog/trace/"
"""Topics of a Trace written beside its log (:mod:`flightlog.run.trace_mcap`): the
controller's output, never one of the log's streams, so every importer skips them."""


def kind_of(msgtype: str) -> str | None:
    """The kind of a message type (any spelling), None when unsupported."""
    return TYPE_KINDS.get(normalize_type(msgtype))


def auto_roles(kind: str, topic: str) -> tuple[str, ...]:
    """Roles a topic of ``kind`` is a candidate for without being named by the user."""
    if kind == "array":
        base = topic.rstrip("/").rsplit("/", 1)[-1]
        return (base,) if base in ALLOWED_ROLES["array"] else ()
    if kind in ("pose", "quat") and PILOT_NAME.search(topic.lower()):
        return ("pilot",)
    return AUTO_ROLES[kind]


# ---- time stamps -------------------------------------------------------------


def stamp_ns(stamp: Any) -> int:
    """A ROS 2 (sec, nanosec), ROS 1 (secs, nsecs) or protobuf (seconds, nanos) time [ns]."""
    for s, n in (("sec", "nanosec"), ("secs", "nsecs"), ("seconds", "nanos")):
        sec = getattr(stamp, s, None)
        if sec is not None:
            return int(sec) * 1_000_000_000 + int(getattr(stamp, n, 0))
    raise ValueError(f"not a time stamp: {stamp!r}")


def header_ns(msg: Any) -> int:
    """``header.stamp`` (ROS) or ``timestamp`` (Foxglove) [ns]; :data:`NO_STAMP` when absent."""
    header = getattr(msg, "header", None)
    if header is not None:
        return stamp_ns(header.stamp)
    ts = getattr(msg, "timestamp", None)
    return NO_STAMP if ts is None else stamp_ns(ts)


# ---- sensor_msgs/Joy -----------------------------------------------------------


@dataclass(frozen=True)
class JoyMapping:
    """How ``sensor_msgs/Joy`` axes become the pilot reference (``[joy]`` in a topic map).

    Defaults follow the ROS ``joy`` driver on a mode-2 gamepad (axes in [-1, 1],
    left/up positive): ``axes[3]`` right stick left/right -> roll, ``axes[4]``
    right stick up/down -> pitch, ``axes[0]`` left stick left/right -> yaw,
    ``axes[1]`` left stick up/down -> height.  Stick right rolls right (positive
    roll about FLU x), stick forward pitches nose down (positive pitch about y),
    stick left yaws left.  The angles are absolute: ``roll = -axes[roll_axis] *
    max_tilt``, ``pitch = axes[pitch_axis] * max_tilt``, ``yaw = axes[yaw_axis] *
    max_yaw``, ``q_usr = q_z(yaw) q_y(pitch) q_x(roll)`` (ZYX), and
    ``z_usr = z_min + (axes[z_axis] + 1) / 2 * (z_max - z_min)`` [m].
    """

    roll_axis: int = 3
    pitch_axis: int = 4
    yaw_axis: int = 0
    z_axis: int = 1
    max_tilt: float = math.radians(30.0)
    max_yaw: float = math.pi
    z_min: float = 0.0
    z_max: float = 2.0

    @classmethod
    def from_table(cls, table: dict[str, Any]) -> JoyMapping:
        """From a TOML ``[joy]`` table (angles in degrees: ``max_tilt_deg``, ``max_yaw_deg``)."""
        kw: dict[str, Any] = {}
        for key in ("roll_axis", "pitch_axis", "yaw_axis", "z_axis"):
            if key in table:
                kw[key] = int(table[key])
        for key in ("z_min", "z_max"):
            if key in table:
                kw[key] = float(table[key])
        if "max_tilt_deg" in table:
            kw["max_tilt"] = math.radians(float(table["max_tilt_deg"]))
        if "max_yaw_deg" in table:
            kw["max_yaw"] = math.radians(float(table["max_yaw_deg"]))
        return cls(**kw)

    def describe(self) -> str:
        """One line for the log's conversions."""
        return (
            f"sensor_msgs/Joy axes -> q_usr (roll = -axes[{self.roll_axis}], pitch = "
            f"axes[{self.pitch_axis}], both x {math.degrees(self.max_tilt):g} deg; yaw = "
            f"axes[{self.yaw_axis}] x {math.degrees(self.max_yaw):g} deg; ZYX) and z_usr = "
            f"axes[{self.z_axis}] mapped from [-1, 1] to [{self.z_min:g}, {self.z_max:g}] m"
        )

    def row(self, axes: Sequence[float]) -> tuple[float, ...]:
        """``(q_usr_w, q_usr_x, q_usr_y, q_usr_z, z_usr)`` for one message's axes."""

        def axis(i: int) -> float:
            return float(axes[i]) if 0 <= i < len(axes) else 0.0

        r = -axis(self.roll_axis) * self.max_tilt / 2
        p = axis(self.pitch_axis) * self.max_tilt / 2
        y = axis(self.yaw_axis) * self.max_yaw / 2
        cr, sr = math.cos(r), math.sin(r)
        cp, sp = math.cos(p), math.sin(p)
        cy, sy = math.cos(y), math.sin(y)
        z = self.z_min + (axis(self.z_axis) + 1.0) / 2.0 * (self.z_max - self.z_min)
        return (
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            z,
        )


# ---- extraction ----------------------------------------------------------------


def _q(o: Any) -> tuple[float, float, float, float]:
    """ROS quaternion (x, y, z, w) -> (w, x, y, z)."""
    return (float(o.w), float(o.x), float(o.y), float(o.z))


def _imu(m: Any) -> tuple[float, ...]:
    a, g = m.linear_acceleration, m.angular_velocity
    ok = 0.0 if float(m.orientation_covariance[0]) == -1.0 else 1.0
    return (
        float(a.x),
        float(a.y),
        float(a.z),
        float(g.x),
        float(g.y),
        float(g.z),
        *_q(m.orientation),
        ok,
    )


def _pose(m: Any) -> tuple[float, ...]:
    if hasattr(m, "rotation"):  # foxglove.FrameTransform
        return (*_q(m.rotation), float(m.translation.z))
    pose = m.pose.pose if hasattr(m.pose, "pose") else m.pose  # WithCovariance or not
    return (*_q(pose.orientation), float(pose.position.z))


def _odom(m: Any) -> tuple[float, ...]:
    pose, v = m.pose.pose, m.twist.twist.linear
    return (*_q(pose.orientation), float(pose.position.z), float(v.x), float(v.y), float(v.z))


EXTRACTORS: dict[str, Callable[[Any], tuple[float, ...]]] = {
    "imu": _imu,
    "quat": lambda m: (*_q(m.quaternion), NAN),
    "pose": _pose,
    "odom": _odom,
    "range": lambda m: (float(m.range), float(m.min_range), float(m.max_range)),
    "scalar": lambda m: (float(m.data),),
    "array": lambda m: tuple(float(x) for x in m.data),
}


def array_labels(msg: Any) -> tuple[str, ...]:
    """Column names of a ``*MultiArray``: ``layout.dim[0].label`` split at commas."""
    dims = list(msg.layout.dim)
    n = len(msg.data)
    label = str(dims[0].label) if dims else ""
    names = tuple(s.strip() for s in label.split(",")) if label else ()
    if len(names) != n or not all(names):
        names = tuple(f"c{i}" for i in range(n))
    return names


def extractor(kind: str, joy: JoyMapping) -> Callable[[Any], tuple[float, ...]]:
    """The row extractor of ``kind`` (Joy needs its axis mapping)."""
    if kind == "joy":
        return lambda m: joy.row(list(m.axes))
    return EXTRACTORS[kind]


class JsonMessage:
    """Attribute access over a decoded JSON object, so JSON messages share the extractors."""

    __slots__ = ("_d",)

    def __init__(self, d: dict[str, Any]) -> None:
        self._d = d

    def __getattr__(self, name: str) -> Any:
        try:
            return wrap_json(self._d[name])
        except KeyError:
            raise AttributeError(name) from None


def wrap_json(value: Any) -> Any:
    """Wrap dicts (recursively through lists) as :class:`JsonMessage`."""
    if isinstance(value, dict):
        return JsonMessage(value)
    if isinstance(value, list):
        return [wrap_json(v) for v in value]
    return value
