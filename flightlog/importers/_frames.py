"""One topic's rows -> one role's canonical columns, with the conversions it took.

Conventions applied here (SPEC section 1):

* ROS quaternions ``(x, y, z, w)`` become ``(w, x, y, z)``, normalised to unit
  length; all-zero quaternions mean "no orientation" and are dropped, as are IMU
  orientations flagged ``orientation_covariance[0] == -1`` (REP-145).
* ``sensor_msgs/Imu`` acceleration and rate are already FLU specific force
  [m/s^2] and body rate [rad/s] (REP-145): taken unchanged.
* ``sensor_msgs/Range``: the range along body z is used as the height ``z``;
  readings outside ``[min_range, max_range]`` become NaN ("not measured").
* ``nav_msgs/Odometry``: ``z`` is ``pose.position.z``; the twist is in the child
  (body) frame (REP-105), so ``z_dot`` is the world-z component of the twist
  rotated by the pose's orientation, or the twist's z as given when the pose
  has no orientation (zero quaternion; flightlog's own writer does this).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.importers._ros import JoyMapping, normalize_type
from flightlog.importers._streams import TopicSink

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
Q = ["q_w", "q_x", "q_y", "q_z"]
Q_USR = ["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z"]


@dataclass
class RoleFrame:
    """Canonical columns of one role (no ``t`` yet) and the times of their rows."""

    role: str
    topic: str
    source: str
    frame: pd.DataFrame
    log_ns: I64
    stamp_ns: I64
    conversions: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def _unit(q: F64) -> tuple[F64, npt.NDArray[np.bool_], int]:
    """Rows of ``q`` (n, 4) normalised, which rows are quaternions at all, how many rescaled."""
    norm = np.linalg.norm(q, axis=1)
    valid = np.isfinite(norm) & (norm > 1e-9)
    off = int(np.sum(valid & (np.abs(norm - 1.0) > 1e-6)))
    out = np.full_like(q, np.nan)
    out[valid] = q[valid] / norm[valid, None]
    return out, valid, off


def _z_dot_world(q: F64, v: F64) -> F64:
    """World z of body vectors ``v`` (n, 3) under unit quaternions ``q`` (n, 4): 3rd row of R(q)."""
    w, x, y, z = q.T
    r: F64 = (
        2 * (x * z - w * y) * v[:, 0]
        + 2 * (y * z + w * x) * v[:, 1]
        + (1 - 2 * (x * x + y * y)) * v[:, 2]
    )
    return r


def role_frame(role: str, sink: TopicSink, joy: JoyMapping) -> RoleFrame | None:
    """The ``role`` stream from ``sink``, or None when it has no usable sample."""
    if sink.acc is None or sink.acc.n == 0:
        return None
    log_ns, stamp_ns, vals = sink.acc.arrays()
    col = dict(zip(sink.columns, vals, strict=True))
    typ = normalize_type(sink.msgtype)
    conv: list[str] = []
    warn: list[str] = []
    keep = np.ones(len(log_ns), bool)
    data: dict[str, F64] = {}
    source = f"{sink.topic} ({typ})"

    def quaternion(names: list[str], what: str) -> None:
        nonlocal keep
        if sink.kind == "imu":
            keep = col["q_ok"] == 1.0
            if not keep.any():  # orientation flagged absent: skip the big temporaries
                return
        q, valid, off = _unit(np.column_stack([col[c] for c in Q]))
        keep = keep & valid
        conv.append(
            f"{sink.topic}: {what} quaternion reordered from ROS (x, y, z, w) to (w, x, y, z)"
        )
        if off:
            warn.append(
                f"{role}: {off} quaternion(s) of {sink.topic} were not unit length "
                "and were normalised"
            )
        data.update({n: q[:, i] for i, n in enumerate(names)})

    if role == "imu":
        data = {c: col[c] for c in ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")}
        conv.append(
            f"{sink.topic}: sensor_msgs/Imu acceleration (specific force, FLU) and rate "
            "taken as is (REP-145)"
        )
    elif role == "attitude":
        quaternion(Q, "orientation")
        if sink.kind == "imu":
            source = f"{sink.topic} orientation ({typ})"
    elif role == "altitude":
        if sink.kind == "range":
            z = col["range"].copy()
            bad = ~np.isfinite(z) | (z < col["min_range"]) | (z > col["max_range"])
            z[bad] = np.nan
            data["z"] = z
            conv.append(f"{sink.topic}: range along body z used as height")
            if bad.any():
                warn.append(
                    f"altitude: {int(bad.sum())} reading(s) of {sink.topic} outside "
                    "[min_range, max_range] set to NaN"
                )
        else:
            key = "value" if sink.kind == "scalar" else "z"
            data["z"] = col[key]
            if sink.kind == "odom":
                q, valid, _ = _unit(np.column_stack([col[c] for c in Q]))
                v = np.column_stack([col["v_x"], col["v_y"], col["v_z"]])
                zd = np.where(valid, _z_dot_world(np.nan_to_num(q), v), v[:, 2])
                if np.isfinite(zd).any():
                    data["z_dot"] = zd
                    how = (
                        "rotated from the child (body) frame"
                        if valid.all()
                        else (
                            "taken as world-aligned (no orientation)"
                            if not valid.any()
                            else "rotated from the body frame where an orientation is given"
                        )
                    )
                    conv.append(f"{sink.topic}: z_dot = world z of twist.linear, {how}")
        keep &= np.isfinite(data["z"]) | (sink.kind == "range")
    elif role == "pilot":
        if sink.kind == "joy":
            data = {c: col[c] for c in (*Q_USR, "z_usr")}
            conv.append(f"{sink.topic}: {joy.describe()}")
        elif sink.kind == "scalar":
            data["z_usr"] = col["value"]
        else:
            q, valid, _ = _unit(np.column_stack([col[c] for c in Q]))
            if valid.any():
                data.update({n: q[:, i] for i, n in enumerate(Q_USR)})
                conv.append(f"{sink.topic}: q_usr reordered from ROS (x, y, z, w) to (w, x, y, z)")
            if np.isfinite(col["z"]).any():
                data["z_usr"] = col["z"]
        if not data:
            return None
        keep &= np.column_stack([np.isfinite(v) for v in data.values()]).any(axis=1)
    else:  # controller, truth: labelled arrays
        data = dict(col)
    if not keep.any():
        return None
    if keep.all():  # the common case: the frame takes the columns as they are, no copy
        frame = pd.DataFrame({k: np.asarray(v, np.float64) for k, v in data.items()}, copy=False)
        return RoleFrame(role, sink.topic, source, frame, log_ns, stamp_ns, conv, warn)
    frame = pd.DataFrame({k: np.asarray(v, np.float64)[keep] for k, v in data.items()})
    return RoleFrame(role, sink.topic, source, frame, log_ns[keep], stamp_ns[keep], conv, warn)
