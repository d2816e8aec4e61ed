"""One topic's rows -> one role's canonical columns, with the conversions it took.

Conventions applied here (SPEC section 1):

* ROS quaternions ``(x, y, z, w)`` become ``(w, x, y, z)``, normalised to unit
  length; all-zero quaternions mean "no orientation" and are dropped, as are IMU
  orientations flagged ``orientation_covariance[0] == -1`` (REP-145) and IMU
  orientations that are the same quaternion in every message while the gyro
  turns (a driver filling the identity, e.g. a ``data_raw`` topic).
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

from flightlog.importers.ros.decode import JoyMapping, normalize_type
from flightlog.importers.streams import TopicSink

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


FROZEN_RATE = 0.5
"""|gyro| [rad/s] above which an orientation that never changes cannot be a measurement."""


def _frozen(q: F64, col: dict[str, F64]) -> bool:
    """Whether every orientation is the same while the same messages' gyro turns."""
    if len(q) < 2 or not (q == q[0]).all():
        return False
    w = np.column_stack([col[f"gyro_{a}"] for a in "xyz"])
    return bool(np.nanmax(np.linalg.norm(w, axis=1)) > FROZEN_RATE)


def _z_dot_world(q: F64, v: F64) -> F64:
    """World z of body vectors ``v`` (n, 3) under unit quaternions ``q`` (n, 4): 3rd row of R(q)."""
    w, x, y, z = q.T
    r: F64 = (
        2 * (x * z - w * y) * v[:, 0]
        + 2 * (y * z + w * x) * v[:, 1]
        + (1 - 2 * (x * x + y * y)) * v[:, 2]
    )
    return r


@dataclass
class _Cols:
    """One sink's columns on their way to a role: what is kept, what was done."""

    topic: str
    kind: str
    col: dict[str, F64]
    keep: npt.NDArray[np.bool_]
    data: dict[str, F64] = field(default_factory=dict)
    conv: list[str] = field(default_factory=list)
    warn: list[str] = field(default_factory=list)

    def quaternion(self, names: list[str], role: str) -> None:
        """Unit (w, x, y, z) from the ROS (x, y, z, w) columns; rows without one dropped."""
        if self.kind == "imu":
            self.keep = self.col["q_ok"] == 1.0
            if not self.keep.any():  # orientation flagged absent: skip the big temporaries
                return
        q, valid, off = _unit(np.column_stack([self.col[c] for c in Q]))
        self.keep &= valid
        if self.kind == "imu" and self.keep.any() and _frozen(q[self.keep], self.col):
            self.keep[:] = False  # e.g. a "data_raw" driver filling the identity
            self.warn.append(
                f"{role}: the orientation of {self.topic} is the same quaternion in every "
                "message while the gyro turns: not an estimate, not used"
            )
            return
        self.conv.append(
            f"{self.topic}: quaternion reordered from ROS (x, y, z, w) to (w, x, y, z)"
        )
        if off:
            self.warn.append(f"{role}: {off} quaternion(s) of {self.topic} were normalised")
        self.data.update({n: q[:, i] for i, n in enumerate(names)})


def _imu(c: _Cols) -> None:
    c.data = {k: c.col[k] for k in ("acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z")}
    c.conv.append(f"{c.topic}: specific force (FLU) and body rate taken as is (REP-145)")


def _altitude(c: _Cols) -> None:
    if c.kind == "range":
        z = c.col["range"].copy()
        bad = ~np.isfinite(z) | (z < c.col["min_range"]) | (z > c.col["max_range"])
        z[bad] = np.nan  # kept as "not measured", not dropped
        c.data["z"] = z
        c.conv.append(f"{c.topic}: range along body z used as height")
        if bad.any():
            c.warn.append(f"altitude: {int(bad.sum())} reading(s) of {c.topic} out of range: NaN")
        return
    c.data["z"] = c.col["value" if c.kind == "scalar" else "z"]
    c.keep &= np.isfinite(c.data["z"])
    if c.kind == "odom":
        q, valid, _ = _unit(np.column_stack([c.col[k] for k in Q]))
        v = np.column_stack([c.col["v_x"], c.col["v_y"], c.col["v_z"]])
        z_dot = np.where(valid, _z_dot_world(np.nan_to_num(q), v), v[:, 2])
        if np.isfinite(z_dot).any():
            c.data["z_dot"] = z_dot
            if valid.all():
                how = "rotated from the child (body) frame"
            elif not valid.any():
                how = "taken as world-aligned (no orientation)"
            else:
                how = "rotated from the body frame where an orientation is given"
            c.conv.append(f"{c.topic}: z_dot = world z of twist.linear, {how}")


def _pilot(c: _Cols, joy: JoyMapping) -> None:
    if c.kind == "joy":
        c.data = {k: c.col[k] for k in (*Q_USR, "z_usr")}
        c.conv.append(f"{c.topic}: {joy.describe()}")
    elif c.kind == "scalar":
        c.data["z_usr"] = c.col["value"]
    else:
        q, valid, _ = _unit(np.column_stack([c.col[k] for k in Q]))
        if valid.any():
            c.data.update({n: q[:, i] for i, n in enumerate(Q_USR)})
            c.conv.append(f"{c.topic}: q_usr reordered from ROS (x, y, z, w) to (w, x, y, z)")
        if np.isfinite(c.col["z"]).any():
            c.data["z_usr"] = c.col["z"]
    if c.data:
        c.keep &= np.column_stack([np.isfinite(v) for v in c.data.values()]).any(axis=1)


def role_frame(role: str, sink: TopicSink, joy: JoyMapping) -> RoleFrame | None:
    """The ``role`` stream from ``sink``, or None when it has no usable sample."""
    if sink.acc is None or sink.acc.n == 0:
        return None
    log_ns, stamp_ns, vals = sink.acc.arrays()
    c = _Cols(
        sink.topic,
        sink.kind,
        dict(zip(sink.columns, vals, strict=True)),
        np.ones(len(log_ns), bool),
    )
    typ = normalize_type(sink.msgtype)
    source = f"{sink.topic} ({typ})"
    if role == "imu":
        _imu(c)
    elif role == "attitude":
        c.quaternion(Q, role)
        if sink.kind == "imu":
            source = f"{sink.topic} orientation ({typ})"
    elif role == "altitude":
        _altitude(c)
    elif role == "pilot":
        _pilot(c, joy)
    else:  # controller, truth: labelled arrays
        c.data = dict(c.col)
    if not c.data or not c.keep.any():
        sink.notes.extend(w for w in c.warn if w not in sink.notes)  # why it is unusable
        return None
    if c.keep.all():  # the common case: the frame takes the columns as they are, no copy
        frame = pd.DataFrame({k: np.asarray(v, np.float64) for k, v in c.data.items()}, copy=False)
        return RoleFrame(role, sink.topic, source, frame, log_ns, stamp_ns, c.conv, c.warn)
    keep = c.keep
    c.warn.append(
        f"{role}: {int((~keep).sum())} sample(s) of {sink.topic} without a usable value (NaN, "
        "infinite or a zero quaternion) dropped"
    )
    frame = pd.DataFrame({k: np.asarray(v, np.float64)[keep] for k, v in c.data.items()})
    return RoleFrame(role, sink.topic, source, frame, log_ns[keep], stamp_ns[keep], c.conv, c.warn)
