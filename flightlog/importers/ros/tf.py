"""The IMU's mounting from ``/tf_static``: its sensor frame rotated into the body frame.

A ROS IMU reports in its own frame (``header.frame_id``, e.g. ``imu_link``);
REP-103/105 put the vehicle's body frame at ``base_link`` and publish the
sensor's fixed mounting as a static transform (``tf2_msgs/TFMessage`` on
``/tf_static``).  A transform with ``header.frame_id = parent`` and
``child_frame_id = child`` gives the child's pose in the parent, so vectors map
as ``v_parent = R v_child + p``.  :class:`StaticTransforms` collects every such
transform of a log; :meth:`StaticTransforms.rotation` chains them (either way
along each edge) from the body frame to a sensor frame.

What the importer does with it (:func:`mount_imu`): specific force and body
rate become ``R_body_imu a`` and ``R_body_imu w``, and an orientation of the
IMU frame in the world becomes that of the body, ``q_world_body = q_world_imu
(x) conj(q_body_imu)``.  The lever arm ``p`` is not compensated (it adds
``w x (w x p) + dw/dt x p`` to the specific force, small on a rigid airframe
near its centre); the conversion line says so.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from flightlog.importers.frames import quat_multiply, rotate_vectors

BODY_FRAME = "base_link"
"""REP-105's body frame; the IMU's mounting is looked up relative to it."""

Quat = tuple[float, float, float, float]


def is_tf_static(topic: str, msgtype: str) -> bool:
    """A static-transform topic (``/tf_static`` of type ``tf2_msgs/TFMessage``)."""
    return topic.rstrip("/").endswith("tf_static") and msgtype.replace("/msg/", "/") in (
        "tf2_msgs/TFMessage",
    )


def _conj(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def _mul(a: Quat, b: Quat) -> Quat:
    r = quat_multiply(np.asarray([a]), np.asarray([b]))[0]
    return (float(r[0]), float(r[1]), float(r[2]), float(r[3]))


@dataclass
class StaticTransforms:
    """Every static transform of a log: (parent, child) -> rotation ``q_parent_child`` (wxyz)
    and translation [m]."""

    edges: dict[tuple[str, str], tuple[Quat, tuple[float, float, float]]] = field(
        default_factory=dict
    )
    failed: int = 0

    def add_message(self, msg: Any) -> None:
        """Record the transforms of one decoded ``tf2_msgs/TFMessage``."""
        try:
            for tr in msg.transforms:
                r, p = tr.transform.rotation, tr.transform.translation
                q = (float(r.w), float(r.x), float(r.y), float(r.z))
                n = float(np.sqrt(sum(c * c for c in q)))
                if not n > 0:
                    continue
                parent = str(tr.header.frame_id).lstrip("/")
                child = str(tr.child_frame_id).lstrip("/")
                qn = (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
                self.edges[(parent, child)] = (qn, (float(p.x), float(p.y), float(p.z)))
        except (AttributeError, TypeError, ValueError):
            self.failed += 1

    def handler(self, decode: Callable[[bytes], Any]) -> Callable[[int, bytes], None]:
        """``handler(log_ns, raw)`` decoding raw TFMessages into this collection."""

        def handle(_log_ns: int, raw: bytes) -> None:
            try:
                self.add_message(decode(raw))
            except Exception:  # a damaged or exotic message: counted, not fatal
                self.failed += 1

        return handle

    def rotation(self, frame: str, body: str = BODY_FRAME) -> tuple[Quat, list[str]] | None:
        """``q_body_frame`` chained through the static tree, and the frames on the way;
        None when ``frame`` is the body or no static chain joins them."""
        frame, body = frame.lstrip("/"), body.lstrip("/")
        if not frame or frame == body:
            return None
        links: dict[str, list[tuple[str, Quat]]] = {}
        for (parent, child), (q, _) in self.edges.items():
            links.setdefault(parent, []).append((child, q))  # v_parent = q v_child
            links.setdefault(child, []).append((parent, _conj(q)))
        seen: dict[str, tuple[Quat, list[str]]] = {body: ((1.0, 0.0, 0.0, 0.0), [body])}
        todo = deque([body])
        while todo:
            here = todo.popleft()
            q_here, path = seen[here]
            for nxt, q in links.get(here, []):
                if nxt not in seen:
                    seen[nxt] = (_mul(q_here, q), [*path, nxt])
                    todo.append(nxt)
        return seen.get(frame)


def mount_imu(frame: pd.DataFrame, q_body_imu: Quat, orientation: bool) -> pd.DataFrame:
    """IMU columns (acc, gyro) of ``frame`` turned into the body; an attitude frame
    (``orientation=True``: columns q_w..q_z of the IMU frame) turned into the body's."""
    out = frame.copy()
    q = np.tile(np.asarray(q_body_imu, np.float64), (len(frame), 1))
    if orientation:
        qs = frame[["q_w", "q_x", "q_y", "q_z"]].to_numpy(np.float64)
        qb = quat_multiply(qs, np.tile(np.asarray(_conj(q_body_imu)), (len(frame), 1)))
        out[["q_w", "q_x", "q_y", "q_z"]] = qb
        return out
    for name in ("acc", "gyro"):
        cols = [f"{name}_{a}" for a in "xyz"]
        out[cols] = rotate_vectors(q, frame[cols].to_numpy(np.float64))
    return out


def describe_mounting(topic: str, sensor: str, q: Quat, path: list[str], orientation: bool) -> str:
    """One conversion line for the applied mounting (of the IMU, or of its orientation)."""
    angle = float(np.degrees(2.0 * np.arccos(min(1.0, abs(q[0])))))
    chain = " -> ".join(path)
    return (
        f"{topic}: {'orientation of the' if orientation else 'specific force and rate in the'} "
        f"IMU frame {sensor!r} turned into the body {BODY_FRAME!r} by the /tf_static "
        f"mounting ({chain}; q_body_imu = ({q[0]:.6g}, {q[1]:.6g}, {q[2]:.6g}, {q[3]:.6g}), "
        f"{angle:.1f} deg; lever arm not compensated)"
    )
