"""MCAP / ROS 1 / ROS 2 importers: type detection, encodings, overrides, the real AR.Drone bag."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.importers import ImportOptions, open_log
from flightlog.importers.ros.fixedblock import IMU, FastDecode, decode_batch
from flightlog.log.align import stream_gaps
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter, Ros2BagWriter

T0 = 1_600_000_000_000_000_000
OPTS = ImportOptions(progress=False)
H2 = get_typestore(Stores.ROS2_HUMBLE)
N1 = get_typestore(Stores.ROS1_NOETIC)


# ---- message builders (rosbags types, either store) ------------------------------------


def _hdr(ts: Any, ns: int, frame: str = "base_link", seq: int = 0) -> Any:
    T = ts.types
    stamp = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    if "seq" in T["std_msgs/msg/Header"].__dataclass_fields__:
        return T["std_msgs/msg/Header"](seq=seq, stamp=stamp, frame_id=frame)
    return T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)


def _q(ts: Any, w: float, x: float, y: float, z: float) -> Any:
    return ts.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def _v(ts: Any, x: float, y: float, z: float) -> Any:
    return ts.types["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def imu_msg(ts: Any, ns: int, acc: Any, gyro: Any, q: Any = None, frame: str = "base_link") -> Any:
    cov = np.zeros(9)
    ocov = cov.copy()
    if q is None:
        q, ocov[0] = (0.0, 0.0, 0.0, 0.0), -1.0
    return ts.types["sensor_msgs/msg/Imu"](
        header=_hdr(ts, ns, frame),
        orientation=_q(ts, *q),
        orientation_covariance=ocov,
        angular_velocity=_v(ts, *gyro),
        angular_velocity_covariance=cov,
        linear_acceleration=_v(ts, *acc),
        linear_acceleration_covariance=cov,
    )


def pose(ts: Any, q: Any, z: float) -> Any:
    T = ts.types
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=z), orientation=_q(ts, *q)
    )


def write_ros2_mcap(path: Path, topics: dict[str, tuple[str, list[tuple[int, Any]]]]) -> Path:
    """An MCAP written with the stock writer (no flightlog metadata), ROS 2 CDR."""
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=4096)
        w.start(profile="ros2", library="test")
        for topic, (typ, msgs) in topics.items():
            sid = w.register_schema(
                typ, "ros2msg", H2.generate_msgdef(typ, ros_version=2)[0].encode()
            )
            cid = w.register_channel(topic, "cdr", sid)
            for ns, m in msgs:
                w.add_message(
                    cid, log_time=ns, data=bytes(H2.serialize_cdr(m, typ)), publish_time=ns
                )
        w.finish()
    return path


def imu_series(ts: Any, n: int = 200, dt: int = 5_000_000) -> list[tuple[int, Any]]:
    rng = np.random.default_rng(7)
    return [
        (T0 + i * dt, imu_msg(ts, T0 + i * dt, (*rng.normal(0, 0.05, 2), 9.81), (0.0, 0.0, 0.0)))
        for i in range(n)
    ]


# ---- the real AR.Drone bag ----------------------------------------------------------------


@pytest.fixture(scope="module")
def ardrone(real_logs: Path) -> Path:
    return real_logs / "ardrone_imu.bag"


def test_ardrone_bag_imports_as_ros1_bz2(ardrone: Path) -> None:
    from flightlog.importers.ros.bag1_salvage import _record_at

    buf = ardrone.read_bytes()
    rec = _record_at(buf, 13 + 4096 + 8)  # the first record after the padded bag header
    assert rec is not None and rec[0]["op"] == b"\x05" and rec[0]["compression"] == b"bz2"
    log = open_log(ardrone, OPTS)
    assert log.metadata.format == "ros1bag"
    imu, t = log["imu"], log["imu"]["t"].to_numpy()
    assert len(imu) == 4308 and t[0] == 0.0
    assert (len(t) - 1) / t[-1] == pytest.approx(46.6, abs=0.1)
    dt = np.diff(t)
    assert dt.min() < 0.015 and dt.max() > 0.9 and np.std(dt) > 0.01  # irregular
    assert log.metadata.topic_map["attitude"] == "/ardrone/imu orientation (sensor_msgs/Imu)"
    q = log["attitude"][["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    assert len(q) == 4308 and np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)
    assert any("(x, y, z, w) to (w, x, y, z)" in c for c in log.metadata.conversions)
    assert log.metadata.time_source == "log" and log.metadata.start_ns == 1352907204594176427


def test_ardrone_fast_path_equals_rosbags_deserializer(ardrone: Path) -> None:
    """Our batched decode against rosbags' own deserializer, every message of the real bag."""
    from rosbags.highlevel import AnyReader

    log = open_log(ardrone, OPTS)
    with AnyReader([ardrone]) as r:
        conn = [c for c in r.connections if c.topic == "/ardrone/imu"]
        msgs = [(t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(connections=conn)]
    ref = np.array(
        [
            [
                m.linear_acceleration.x,
                m.linear_acceleration.y,
                m.linear_acceleration.z,
                m.angular_velocity.x,
                m.angular_velocity.y,
                m.angular_velocity.z,
                m.orientation.w,
                m.orientation.x,
                m.orientation.y,
                m.orientation.z,
            ]
            for _, m in msgs
        ]
    )
    np.testing.assert_array_equal(log["imu"].iloc[:, 1:].to_numpy(), ref[:, :6])
    # the quaternions are renormalised: |q| = 1 +- 1e-16 in the bag, so they move by an ulp
    np.testing.assert_allclose(
        log["attitude"].iloc[:, 1:].to_numpy(), ref[:, 6:], rtol=0, atol=1e-15
    )
    t_ref = (np.array([t for t, _ in msgs]) - msgs[0][0]) * 1e-9
    np.testing.assert_array_equal(log["imu"]["t"].to_numpy(), t_ref)


def test_ardrone_gap_and_free_fall(ardrone: Path) -> None:
    log = open_log(ardrone, OPTS)
    imu = log["imu"]
    t = imu["t"].to_numpy()
    long = [g for g in stream_gaps("imu", t) if g.duration > 0.5]
    assert len(long) == 1
    assert long[0].start == pytest.approx(34.08, abs=0.05) and long[0].duration == pytest.approx(
        1.0, abs=0.01
    )
    a = np.linalg.norm(imu[["acc_x", "acc_y", "acc_z"]].to_numpy(), axis=1)
    fall = (t >= 21.42) & (t <= 21.86)
    assert (
        fall.sum() >= 20 and a[fall].max() < 2.0 and a[fall].min() == pytest.approx(0.37, abs=0.01)
    )
    assert np.median(a) == pytest.approx(9.71, abs=0.05)


def test_ardrone_header_time_source(ardrone: Path) -> None:
    log = open_log(ardrone, ImportOptions(progress=False, time_source="header"))
    assert log.metadata.time_source == "header"
    assert log.metadata.start_ns == 1352907204593772365  # the first header stamp
    assert log.metadata.conversions[0].startswith("t = header.stamp")
    dt = np.diff(log["imu"]["t"].to_numpy()) * 1e3
    assert dt.min() == pytest.approx(11.7, abs=0.05) and dt.max() == pytest.approx(999.4, abs=0.05)
    assert np.median(dt) == pytest.approx(20.0, abs=0.05) and (dt > 0).all()


@pytest.mark.parametrize(
    ("writer", "name"),
    [
        (McapWriter(), "a.mcap"),
        (Ros2BagWriter("sqlite3"), "a2"),
        (Ros2BagWriter("mcap"), "a3"),
        (Ros1BagWriter(), "a.bag"),
    ],
    ids=["mcap", "ros2-sqlite3", "ros2-mcap", "ros1-lz4"],
)
def test_ardrone_converted_imports_identically(
    ardrone: Path, tmp_path: Path, writer: Any, name: str
) -> None:
    original = open_log(ardrone, OPTS)
    back = open_log(writer.write(original, tmp_path / name), OPTS)
    assert back.metadata.start_ns == original.metadata.start_ns
    assert set(back.streams) == {"imu", "attitude"}
    for role in ("imu", "attitude"):
        assert list(back[role].columns) == list(original[role].columns)
        np.testing.assert_allclose(
            back[role].to_numpy(), original[role].to_numpy(), rtol=0, atol=1e-9
        )


# ---- the batched Imu decoder ---------------------------------------------------------------


@pytest.mark.parametrize("ros1", [False, True])
def test_decode_imu_matches_rosbags_for_any_frame_id(ros1: bool) -> None:
    ts = N1 if ros1 else H2
    rng = np.random.default_rng(1)
    msgs, raw = [], []
    for i in range(300):
        frame = "f" * int(rng.integers(0, 13))  # lengths change the padding in CDR
        q = tuple(rng.normal(size=4)) if i % 3 else None
        m = imu_msg(
            ts, T0 + i * 1_000_003, tuple(rng.normal(size=3)), tuple(rng.normal(size=3)), q, frame
        )
        msgs.append(m)
        raw.append(
            bytes(
                ts.serialize_ros1(m, "sensor_msgs/msg/Imu")
                if ros1
                else ts.serialize_cdr(m, "sensor_msgs/msg/Imu")
            )
        )
    stamps, rows, ok = decode_batch(raw, FastDecode(IMU, "ros1" if ros1 else "cdr"))
    assert ok.all()
    for i, m in enumerate(msgs):
        ref = (
            m.linear_acceleration.x,
            m.linear_acceleration.y,
            m.linear_acceleration.z,
            m.angular_velocity.x,
            m.angular_velocity.y,
            m.angular_velocity.z,
            m.orientation.w,
            m.orientation.x,
            m.orientation.y,
            m.orientation.z,
            0.0 if m.orientation_covariance[0] == -1 else 1.0,
        )
        assert tuple(rows[i]) == ref
        assert stamps[i] == T0 + i * 1_000_003


def test_big_endian_cdr_falls_back_to_the_generic_decoder(tmp_path: Path) -> None:
    """A big-endian payload does not fit the fast layout; it is decoded the slow way, in place."""
    from mcap.writer import Writer

    msgs = imu_series(H2, 50)
    path = tmp_path / "be.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(
            "sensor_msgs/msg/Imu",
            "ros2msg",
            H2.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)[0].encode(),
        )
        cid = w.register_channel("/imu", "cdr", sid)
        for i, (ns, m) in enumerate(msgs):
            data = bytes(H2.serialize_cdr(m, "sensor_msgs/msg/Imu", little_endian=i % 2 == 0))
            w.add_message(cid, log_time=ns, data=data, publish_time=ns)
        w.finish()
    *_, ok = decode_batch(
        [bytes(H2.serialize_cdr(msgs[0][1], "sensor_msgs/msg/Imu", little_endian=False))],
        FastDecode(IMU, "cdr"),
    )
    assert not ok.any()
    log = open_log(path, OPTS)
    np.testing.assert_array_equal(
        log["imu"]["acc_x"].to_numpy(), [m.linear_acceleration.x for _, m in msgs]
    )
    np.testing.assert_allclose(
        log["imu"]["t"].to_numpy(), np.arange(50) * 0.005, rtol=0, atol=1e-12
    )


# ---- detection by type, conversions ---------------------------------------------------------


def test_range_pose_odometry_joy_detection(tmp_path: Path) -> None:
    T = H2.types
    ns = [T0 + i * 40_000_000 for i in range(25)]
    rng = np.random.default_rng(3)
    ranges = rng.uniform(0.1, 7.0, 25)
    rng_msgs = [
        (
            n,
            T["sensor_msgs/msg/Range"](
                header=_hdr(H2, n),
                radiation_type=0,
                field_of_view=0.5,
                min_range=0.2,
                max_range=6.0,
                range=float(r),
            ),
        )
        for n, r in zip(ns, ranges, strict=True)
    ]
    quats = Rotation.random(25, random_state=5).as_quat()  # x, y, z, w
    cov = T["geometry_msgs/msg/PoseWithCovariance"]
    pwc = [
        (
            n,
            T["geometry_msgs/msg/PoseWithCovarianceStamped"](
                header=_hdr(H2, n),
                pose=cov(pose=pose(H2, (q[3], q[0], q[1], q[2]), 1.0), covariance=np.zeros(36)),
            ),
        )
        for n, q in zip(ns, quats, strict=True)
    ]
    axes = rng.uniform(-1, 1, (25, 5))
    joy = [
        (
            n,
            T["sensor_msgs/msg/Joy"](
                header=_hdr(H2, n), axes=a.astype(np.float32), buttons=np.zeros(0, np.int32)
            ),
        )
        for n, a in zip(ns, axes, strict=True)
    ]
    sp = [
        (
            n,
            T["geometry_msgs/msg/PoseStamped"](
                header=_hdr(H2, n), pose=pose(H2, (1.0, 0.0, 0.0, 0.0), 2.0)
            ),
        )
        for n in ns
    ]
    path = write_ros2_mcap(
        tmp_path / "x.mcap",
        {
            "/imu": ("sensor_msgs/msg/Imu", imu_series(H2)),
            "/sonar": ("sensor_msgs/msg/Range", rng_msgs),
            "/pose": ("geometry_msgs/msg/PoseWithCovarianceStamped", pwc),
            "/joy": ("sensor_msgs/msg/Joy", joy),
            "/setpoint/pose": ("geometry_msgs/msg/PoseStamped", sp),
        },
    )
    log = open_log(path, OPTS)
    assert log.metadata.topic_map["altitude"].startswith("/sonar ")
    assert "/sonar: range along body z used as height" in log.metadata.conversions
    z = log["altitude"]["z"].to_numpy()
    valid = (ranges >= 0.2) & (ranges <= 6.0)
    np.testing.assert_allclose(z[valid], ranges[valid].astype(np.float32), rtol=0, atol=0)
    assert np.isnan(z[~valid]).all() and (~valid).any()
    got_q = log["attitude"][["q_x", "q_y", "q_z", "q_w"]].to_numpy()
    np.testing.assert_allclose(got_q, quats, atol=1e-15)
    # the pose topic named like a setpoint is a pilot reference, and wins over the joystick
    assert log.metadata.topic_map["pilot"].startswith("/setpoint/pose ")
    assert any("/joy" in w and "pilot" in w for w in log.metadata.warnings)
    log = open_log(path, ImportOptions(progress=False, topics={"pilot": "/joy"}))
    ref = Rotation.from_euler(
        "ZYX",
        np.column_stack(
            [
                axes[:, 0] * math.pi,
                axes[:, 4].astype(np.float32) * math.radians(30),
                -axes[:, 3].astype(np.float32) * math.radians(30),
            ]
        ),
    )
    qu = log["pilot"][["q_usr_x", "q_usr_y", "q_usr_z", "q_usr_w"]].to_numpy()
    np.testing.assert_allclose(np.abs(np.sum(qu * ref.as_quat(), axis=1)), 1.0, atol=1e-6)
    np.testing.assert_allclose(
        log["pilot"]["z_usr"], (axes[:, 1].astype(np.float32) + 1.0), atol=1e-6
    )


def test_joy_mapping_from_toml(tmp_path: Path) -> None:
    T = H2.types
    ns = [T0 + i * 10**8 for i in range(5)]
    joy = [
        (
            n,
            T["sensor_msgs/msg/Joy"](
                header=_hdr(H2, n),
                axes=np.array([0, 0, 0.5, 0, 0], np.float32),
                buttons=np.zeros(0, np.int32),
            ),
        )
        for n in ns
    ]
    path = write_ros2_mcap(
        tmp_path / "j.mcap",
        {"/imu": ("sensor_msgs/msg/Imu", imu_series(H2)), "/joy": ("sensor_msgs/msg/Joy", joy)},
    )
    m = tmp_path / "map.toml"
    m.write_text("[joy]\nroll_axis = 2\nmax_tilt_deg = 40\nz_axis = 9\nz_min = 1.0\nz_max = 3.0\n")
    log = open_log(path, ImportOptions(progress=False, mapping=m))
    q = log["pilot"][["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z"]].to_numpy()[0]
    np.testing.assert_allclose(
        q, [math.cos(math.radians(10)), -math.sin(math.radians(10)), 0, 0], atol=1e-12
    )
    assert log["pilot"]["z_usr"].iloc[0] == 2.0  # a missing axis reads 0: the middle of [1, 3]


def test_odometry_twist_rotated_into_world_z(tmp_path: Path) -> None:
    T = H2.types
    rot = Rotation.random(30, random_state=2)
    v_body = np.random.default_rng(2).normal(size=(30, 3))
    msgs = []
    for i, (q, v) in enumerate(zip(rot.as_quat(), v_body, strict=True)):
        n = T0 + i * 10**7
        twist = T["geometry_msgs/msg/Twist"](linear=_v(H2, *v), angular=_v(H2, 0, 0, 0))
        msgs.append(
            (
                n,
                T["nav_msgs/msg/Odometry"](
                    header=_hdr(H2, n, "odom"),
                    child_frame_id="base_link",
                    pose=T["geometry_msgs/msg/PoseWithCovariance"](
                        pose=pose(H2, (q[3], q[0], q[1], q[2]), 0.1 * i), covariance=np.zeros(36)
                    ),
                    twist=T["geometry_msgs/msg/TwistWithCovariance"](
                        twist=twist, covariance=np.zeros(36)
                    ),
                ),
            )
        )
    log = open_log(
        write_ros2_mcap(tmp_path / "o.mcap", {"/odom": ("nav_msgs/msg/Odometry", msgs)}), OPTS
    )
    np.testing.assert_allclose(log["altitude"]["z_dot"], rot.apply(v_body)[:, 2], atol=1e-12)
    np.testing.assert_allclose(log["altitude"]["z"], 0.1 * np.arange(30), atol=1e-15)
    assert log.metadata.topic_map["attitude"].startswith("/odom ")
    assert any("rotated from the child (body) frame" in c for c in log.metadata.conversions)


def test_scalar_topics_only_when_named(tmp_path: Path) -> None:
    T = H2.types
    h = [(T0 + i * 10**8, T["std_msgs/msg/Float64"](data=0.5 + i)) for i in range(10)]
    path = write_ros2_mcap(
        tmp_path / "s.mcap",
        {"/imu": ("sensor_msgs/msg/Imu", imu_series(H2)), "/height": ("std_msgs/msg/Float64", h)},
    )
    assert "altitude" not in open_log(path, OPTS)
    log = open_log(path, ImportOptions(progress=False, topics={"altitude": "/height"}))
    np.testing.assert_array_equal(log["altitude"]["z"], 0.5 + np.arange(10))
    m = tmp_path / "map.toml"
    m.write_text('[topics]\npilot = "/height"\n')
    log = open_log(path, ImportOptions(progress=False, mapping=m, time_source="header"))
    np.testing.assert_array_equal(log["pilot"]["z_usr"], 0.5 + np.arange(10))
    assert any("/height has no header stamps; log time used" in w for w in log.metadata.warnings)


def test_two_imus_warn_and_override_chooses(tmp_path: Path) -> None:
    a, b = imu_series(H2, 100), imu_series(H2, 60)
    path = write_ros2_mcap(
        tmp_path / "2.mcap",
        {"/imu_a": ("sensor_msgs/msg/Imu", a), "/imu_b": ("sensor_msgs/msg/Imu", b)},
    )
    log = open_log(path, OPTS)
    assert len(log["imu"]) == 100
    assert any("using /imu_a; also found /imu_b" in w for w in log.metadata.warnings)
    assert len(open_log(path, ImportOptions(progress=False, topics={"imu": "/imu_b"}))["imu"]) == 60


def test_header_vs_log_time(tmp_path: Path) -> None:
    """Header stamps 7 ms before the record time: the choice shifts every sample and is recorded."""
    from rosbags.rosbag2 import Writer

    bag = tmp_path / "lag"
    with Writer(bag, version=9) as w:
        c = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=H2)
        for ns, m in imu_series(H2, 40):
            w.write(
                c,
                ns + 7_000_000 + (ns // 10**6 % 3) * 1000,
                bytes(H2.serialize_cdr(m, "sensor_msgs/msg/Imu")),
            )
    log_t = open_log(bag, OPTS)
    hdr_t = open_log(bag, ImportOptions(progress=False, time_source="header"))
    assert log_t.metadata.time_source == "log" and hdr_t.metadata.time_source == "header"
    assert log_t.metadata.start_ns - hdr_t.metadata.start_ns == 7_000_000 + (T0 // 10**6 % 3) * 1000
    np.testing.assert_allclose(hdr_t["imu"]["t"], np.arange(40) * 0.005, atol=1e-12)


# ---- other encodings ------------------------------------------------------------------------


def test_ros1_encoded_mcap(tmp_path: Path) -> None:
    from mcap.writer import Writer

    msgs = imu_series(N1, 80)
    path = tmp_path / "r1.mcap"
    q = [
        (
            T0 + i * 10**7,
            N1.types["geometry_msgs/msg/QuaternionStamped"](
                header=_hdr(N1, T0 + i * 10**7), quaternion=_q(N1, 0.0, 0.0, 0.0, 1.0)
            ),
        )
        for i in range(8)
    ]
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="ros1", library="test")
        for topic, typ, series in (
            ("/imu", "sensor_msgs/msg/Imu", msgs),
            ("/att", "geometry_msgs/msg/QuaternionStamped", q),
        ):
            text, _ = N1.generate_msgdef(typ, ros_version=1)
            sid = w.register_schema(typ.replace("/msg/", "/"), "ros1msg", text.encode())
            cid = w.register_channel(topic, "ros1", sid)
            for ns, m in series:
                w.add_message(
                    cid, log_time=ns, data=bytes(N1.serialize_ros1(m, typ)), publish_time=ns
                )
        w.finish()
    log = open_log(path, OPTS)
    np.testing.assert_array_equal(log["imu"]["acc_y"], [m.linear_acceleration.y for _, m in msgs])
    np.testing.assert_array_equal(log["attitude"][["q_w", "q_z"]].to_numpy()[0], [0.0, 1.0])


def test_foxglove_protobuf_poses(tmp_path: Path) -> None:
    from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
    from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
    from mcap_protobuf.writer import Writer

    rot = Rotation.random(20, random_state=9).as_quat()
    path = tmp_path / "fox.mcap"
    with path.open("wb") as fh, Writer(fh) as w:
        for i, q in enumerate(rot):
            n = T0 + i * 50_000_000
            p = PoseInFrame(frame_id="world")
            p.timestamp.FromNanoseconds(n + 1000)
            (
                p.pose.orientation.x,
                p.pose.orientation.y,
                p.pose.orientation.z,
                p.pose.orientation.w,
            ) = q
            w.write_message("/fox/pose", p, log_time=n, publish_time=n)
            tf = FrameTransform(parent_frame_id="world", child_frame_id="base")
            tf.timestamp.FromNanoseconds(n)
            tf.rotation.w, tf.translation.z = 1.0, 0.5 * i
            w.write_message("/tf", tf, log_time=n, publish_time=n)
    log = open_log(
        path, ImportOptions(progress=False, topics={"altitude": "/tf"}, time_source="header")
    )
    assert log.metadata.topic_map["attitude"] == "/fox/pose (foxglove/PoseInFrame)"
    np.testing.assert_allclose(
        log["attitude"][["q_x", "q_y", "q_z", "q_w"]].to_numpy(), rot, atol=1e-15
    )
    np.testing.assert_array_equal(log["altitude"]["z"], 0.5 * np.arange(20))
    assert log.metadata.start_ns == T0  # the FrameTransform stamps; the poses are 1 us later
    np.testing.assert_allclose(log["attitude"]["t"], np.arange(20) * 0.05 + 1e-6, atol=1e-12)


def test_json_messages_and_unsupported_encodings(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "j.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        sid = w.register_schema("sensor_msgs/msg/Imu", "jsonschema", b"{}")
        cid = w.register_channel("/imu", "json", sid)
        cbor = w.register_channel(
            "/other", "cbor", w.register_schema("sensor_msgs/msg/Imu", "", b"")
        )
        for i in range(30):
            ns = T0 + i * 10**7
            m = {
                "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "b"},
                "orientation": {"x": math.sin(0.01 * i), "y": 0, "z": 0, "w": math.cos(0.01 * i)},
                "orientation_covariance": [0.0] * 9,
                "angular_velocity": {"x": 0.1 * i, "y": 0, "z": 0},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": 0, "y": 0, "z": 9.8},
                "linear_acceleration_covariance": [0.0] * 9,
            }
            w.add_message(cid, log_time=ns, data=json.dumps(m).encode(), publish_time=ns)
            w.add_message(cbor, log_time=ns, data=b"\xa0", publish_time=ns)
        w.finish()
    log = open_log(path, OPTS)
    np.testing.assert_allclose(log["imu"]["gyro_x"], 0.1 * np.arange(30))
    assert len(log["attitude"]) == 30
    assert any(
        "/other" in w and "'cbor'" in w and "not supported" in w for w in log.metadata.warnings
    )


# ---- bad requests and files ------------------------------------------------------------------


def test_topic_overrides_are_checked(tmp_path: Path) -> None:
    path = McapWriter().write(_small_log(), tmp_path / "x.mcap")
    with pytest.raises(MissingStreamError, match=r"'/nope' is not in the log \(topics: /attitude"):
        open_log(path, ImportOptions(progress=False, topics={"imu": "/nope"}))
    with pytest.raises(MissingStreamError, match="sensor_msgs/Imu, which cannot give the altitude"):
        open_log(path, ImportOptions(progress=False, topics={"altitude": "/imu"}))
    with pytest.raises(MissingStreamError, match="unknown role"):
        open_log(path, ImportOptions(progress=False, topics={"baro": "/imu"}))
    with pytest.raises(MissingStreamError, match="no usable sample"):  # orientation flagged absent
        open_log(path, ImportOptions(progress=False, topics={"attitude": "/imu"}))
    bad = tmp_path / "bad.toml"
    bad.write_text("[columns]\nx = 1\n")
    with pytest.raises(LogFormatError, match=r"bad.toml: unknown table\(s\) columns"):
        open_log(path, ImportOptions(progress=False, mapping=bad))


def _small_log() -> Any:
    from flightlog.importers.csv.canonical import frame_to_log
    from flightlog.log.synthetic import synthetic_throw

    log = frame_to_log(Path("mem"), synthetic_throw(rate=100.0))
    log.metadata.source = ""
    return log


def test_ros2_dir_without_metadata_yaml(tmp_path: Path) -> None:
    """sqlite3 storage is read from its own tables (issue 26); mcap storage is refused."""
    full = open_log(Ros2BagWriter().write(_small_log(), tmp_path / "full"), OPTS)
    bag = Ros2BagWriter().write(_small_log(), tmp_path / "bag")
    (bag / "metadata.yaml").unlink()
    log = open_log(bag, OPTS)
    assert {r: len(df) for r, df in log.streams.items()} == {
        r: len(df) for r, df in full.streams.items()
    }
    assert log.metadata.warnings[0].startswith("no metadata.yaml beside bag.db3")
    mc = Ros2BagWriter("mcap").write(_small_log(), tmp_path / "mc")
    (mc / "metadata.yaml").unlink()
    with pytest.raises(
        LogFormatError, match=r"mc: looks like a ROS 2 bag \(mc.*mcap\) but has no metadata.yaml"
    ):
        open_log(mc, OPTS)


@pytest.mark.parametrize(
    "content",
    [b"", os.urandom(3000), b"#ROSBAG V2.0\n" + os.urandom(50)],
    ids=["empty", "random", "rosbag-header-then-random"],  # fixed ids: xdist's workers agree
)
def test_empty_and_random_files(tmp_path: Path, content: bytes) -> None:
    p = tmp_path / "junk.bag"
    p.write_bytes(content)
    with pytest.raises(LogFormatError, match=r"junk\.bag: "):
        open_log(p, OPTS)


def test_corrupt_sqlite_storage(tmp_path: Path) -> None:
    bag = Ros2BagWriter().write(_small_log(), tmp_path / "bag")
    db = bag / "bag.db3"
    db.write_bytes(db.read_bytes()[:100] + os.urandom(4000))
    with pytest.raises(LogFormatError, match="unreadable ROS 2 bag"):
        open_log(bag, OPTS)


def test_reading_writes_nothing_next_to_the_input(tmp_path: Path) -> None:
    log = _small_log()
    inputs = [
        Ros2BagWriter().write(log, tmp_path / "b2"),
        Ros2BagWriter("mcap").write(log, tmp_path / "b3"),
        Ros1BagWriter().write(log, tmp_path / "b.bag"),
        McapWriter().write(log, tmp_path / "m.mcap"),
    ]
    before = sorted(str(p) for p in tmp_path.rglob("*"))
    mtimes = {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")}
    for p in inputs:
        assert len(open_log(p, OPTS)["imu"]) == len(log["imu"])
    assert sorted(str(p) for p in tmp_path.rglob("*")) == before
    assert {p: p.stat().st_mtime_ns for p in tmp_path.rglob("*")} == mtimes


def test_ros2_bag_without_definitions_uses_the_humble_typestore(tmp_path: Path) -> None:
    """Older ROS 2 bags store no message definitions; rosbags alone refuses them."""
    import re
    import sqlite3

    from rosbags.highlevel import AnyReader, AnyReaderError

    log = _small_log()
    bag = Ros2BagWriter().write(log, tmp_path / "old")
    with sqlite3.connect(bag / "old.db3") as db:
        db.execute("DELETE FROM message_definitions")
    meta = bag / "metadata.yaml"
    meta.write_text(
        re.sub(r"type_description_hash: \S+", "type_description_hash: ''", meta.read_text())
    )
    with pytest.raises(AnyReaderError, match="no type definitions"), AnyReader([bag]):
        pass
    back = open_log(bag, OPTS)
    np.testing.assert_allclose(back["imu"].to_numpy(), log["imu"].to_numpy(), rtol=0, atol=1e-9)
