"""ROS bags as they come from other people's robots (issue 13, item 2).

Each case was seen on a public bag; the tests rebuild it faithfully with rosbags' own
writers, mostly from the real AR.Drone bag's messages:

* a bag with no topic flightlog decodes (PlotJuggler's ``out.bag``: rosout only) said
  ``KeyError 0``;
* a ``.db3`` given directly was refused;
* a killed recorder leaves the messages of a sqlite3 bag in its write-ahead log
  (rosbags yields none of them);
* wheel odometry beside an IMU with its own orientation (robot_localization's
  ``test2.bag``, a Jackal) was taken for the attitude, and the gyro compared with it;
* receive times in bursts (PlotJuggler's ``tilt_laser.bag``: an Xsens MTi-G at 20 Hz
  logged in pairs 0.7 ms apart) read as 1358 Hz with 11 false gaps;
* an IMU mounted in its own frame with the mounting on ``/tf_static``.
"""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from scipy.spatial.transform import Rotation

from flightlog.errors import MissingStreamError
from flightlog.importers import ImportOptions, open_log
from flightlog.log.align import stream_gaps
from flightlog.writers.rosbag import Ros2BagWriter
from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot

OPTS = ImportOptions(progress=False)
N1 = get_typestore(Stores.ROS1_NOETIC)
N1.register(
    get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage")
)
H2 = get_typestore(Stores.ROS2_HUMBLE)


@pytest.fixture(scope="module")
def ardrone_msgs(real_logs: Path) -> list[tuple[int, Any]]:
    """(log time, decoded sensor_msgs/Imu) of the real AR.Drone bag."""
    out = []
    with AnyReader([real_logs / "ardrone_imu.bag"]) as r:
        conns = [c for c in r.connections if c.topic == "/ardrone/imu"]
        for c, t, raw in r.messages(connections=conns):
            out.append((t, r.deserialize(raw, c.msgtype)))
    return out


def write_bag1(path: Path, topics: dict[str, tuple[str, list[tuple[int, Any]]]]) -> Path:
    """A ROS 1 bag written by rosbags (Noetic definitions)."""
    from rosbags.rosbag1 import Writer

    with Writer(path) as w:
        conns = {t: w.add_connection(t, typ, typestore=N1) for t, (typ, _) in topics.items()}
        rows = sorted(
            ((ns, k, t, m) for t, (_, msgs) in topics.items() for k, (ns, m) in enumerate(msgs)),
            key=lambda r: (r[0], r[1]),
        )
        for ns, _, t, m in rows:
            w.write(conns[t], ns, N1.serialize_ros1(m, topics[t][0]))
    return path


def write_bag2(path: Path, topics: dict[str, tuple[str, list[tuple[int, Any]]]]) -> Path:
    """A ROS 2 sqlite3 bag written by rosbags (Humble definitions)."""
    from rosbags.rosbag2 import Writer

    with Writer(path, version=Writer.VERSION_LATEST) as w:
        conns = {t: w.add_connection(t, typ, typestore=H2) for t, (typ, _) in topics.items()}
        for t, (typ, msgs) in topics.items():
            for ns, m in msgs:
                w.write(conns[t], ns, H2.serialize_cdr(m, typ))
    return path


def _stamp(ts: Any, ns: int) -> Any:
    return ts.types["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ts: Any, ns: int, frame: str) -> Any:
    H = ts.types["std_msgs/msg/Header"]
    if "seq" in H.__dataclass_fields__:
        return H(seq=0, stamp=_stamp(ts, ns), frame_id=frame)
    return H(stamp=_stamp(ts, ns), frame_id=frame)


def _vec(ts: Any, v: Any) -> Any:
    return ts.types["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _quat(ts: Any, wxyz: Any) -> Any:
    w, x, y, z = (float(c) for c in wxyz)
    return ts.types["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)


def imu(
    ts: Any,
    ns: int,
    acc: Any,
    gyro: Any,
    q: Any,
    frame: str = "base_link",
    stamp: int | None = None,
) -> Any:
    """A sensor_msgs/Imu; ``q`` None: no orientation (covariance[0] = -1, REP-145)."""
    ocov = np.zeros(9)
    if q is None:
        q, ocov[0] = (0.0, 0.0, 0.0, 0.0), -1.0
    return ts.types["sensor_msgs/msg/Imu"](
        header=_header(ts, ns if stamp is None else stamp, frame),
        orientation=_quat(ts, q),
        orientation_covariance=ocov,
        angular_velocity=_vec(ts, gyro),
        angular_velocity_covariance=np.zeros(9),
        linear_acceleration=_vec(ts, acc),
        linear_acceleration_covariance=np.zeros(9),
    )


def arrays(msgs: list[tuple[int, Any]]) -> tuple[np.ndarray, ...]:
    """(log ns, acc (n, 3), gyro (n, 3), q wxyz (n, 4)) of decoded Imu messages."""
    t = np.array([ns for ns, _ in msgs], np.int64)
    acc = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
                    for _, m in msgs])  # fmt: skip
    gyro = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                     for _, m in msgs])  # fmt: skip
    q = np.array([[m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z]
                  for _, m in msgs])  # fmt: skip
    return t, acc, gyro, q / np.linalg.norm(q, axis=1)[:, None]


# ---- a bag without any topic flightlog decodes ----------------------------------------------


def _log_msg(ts: Any, ns: int, text: str) -> Any:
    T = ts.types
    if "rosgraph_msgs/msg/Log" in T:
        return T["rosgraph_msgs/msg/Log"](
            header=_header(ts, ns, ""), level=2, name="/node", msg=text, file="f.cpp",
            function="main", line=1, topics=[],
        )  # fmt: skip
    return T["rcl_interfaces/msg/Log"](
        stamp=_stamp(ts, ns), level=20, name="node", msg=text, file="f.cpp", function="main",
        line=1,
    )  # fmt: skip


def test_a_bag_of_rosout_only_says_no_imu_stream(tmp_path: Path) -> None:
    """PlotJuggler's out.bag (rosout only) ended in 'unreadable ROS 1 bag: KeyError 0'."""
    t0 = 1_500_000_000_000_000_000
    msgs = [(t0 + i * 10**8, _log_msg(N1, t0 + i * 10**8, f"line {i}")) for i in range(7)]
    bag = write_bag1(tmp_path / "out.bag", {"/rosout": ("rosgraph_msgs/msg/Log", msgs)})
    with pytest.raises(MissingStreamError, match=r"no IMU stream.*/rosout \(rosgraph_msgs/Log, 7"):
        open_log(bag, OPTS)
    before = snapshot(tmp_path)
    result = run_cli(["info", str(bag)], cwd=tmp_path)
    assert_clean_failure(result, names=bag, reason="no IMU stream")
    assert "KeyError" not in result.stderr
    assert_unchanged(tmp_path, before)


def test_a_ros2_bag_of_undecodable_types_lists_its_topics(tmp_path: Path) -> None:
    t0 = 1_588_512_872_785_162_138
    T = H2.types
    chatter = [(t0 + i * 10**8, T["std_msgs/msg/String"](data=f"hi {i}")) for i in range(4)]
    logs = [(t0 + i * 10**8, _log_msg(H2, t0 + i * 10**8, "x")) for i in range(3)]
    bag = write_bag2(
        tmp_path / "b2",
        {
            "/chatter": ("std_msgs/msg/String", chatter),
            "/rosout": ("rcl_interfaces/msg/Log", logs),
        },
    )
    with pytest.raises(MissingStreamError) as err:
        open_log(bag, OPTS)
    text = str(err.value)
    assert "no IMU stream" in text and "KeyError" not in text
    assert "/chatter (std_msgs/String, 4 msgs)" in text
    assert "/rosout (rcl_interfaces/Log, 3 msgs)" in text


# ---- ROS 2 storage -----------------------------------------------------------------------------


@pytest.fixture()
def ros2_bag(tmp_path: Path, real_logs: Path) -> Path:
    """The AR.Drone bag as a ROS 2 sqlite3 bag (flightlog's writer)."""
    log = open_log(real_logs / "ardrone_imu.bag", OPTS)
    return Ros2BagWriter().write(log, tmp_path / "ardrone2")


def test_a_db3_storage_file_reads_as_its_bag(ros2_bag: Path) -> None:
    whole = open_log(ros2_bag, OPTS)
    direct = open_log(ros2_bag / "ardrone2.db3", OPTS)
    assert direct.metadata.format == "ros2bag"
    for role in ("imu", "attitude"):
        np.testing.assert_array_equal(direct[role].to_numpy(), whole[role].to_numpy())


def _move_messages_into_wal(bag: Path, dest: Path) -> None:
    """What a killed recorder leaves: the rows in ``NAME.db3-wal``, the database empty."""
    db = next(bag.glob("*.db3"))
    con = sqlite3.connect(db)
    rows = con.execute("SELECT * FROM messages").fetchall()
    con.execute("DELETE FROM messages")
    con.commit()
    con.execute("VACUUM")
    con.close()
    con = sqlite3.connect(db, isolation_level=None)
    assert con.execute("PRAGMA journal_mode=WAL").fetchone()[0] == "wal"
    con.execute("PRAGMA wal_autocheckpoint=0")
    con.executemany(f"INSERT INTO messages VALUES ({','.join('?' * len(rows[0]))})", rows)
    shutil.copytree(bag, dest)  # copied while the writer still holds the log open
    con.close()


def test_messages_in_a_write_ahead_log_are_read_not_lost(ros2_bag: Path, tmp_path: Path) -> None:
    wal = tmp_path / "killed"
    _move_messages_into_wal(ros2_bag, wal)
    assert (wal / "ardrone2.db3-wal").stat().st_size > 0
    with AnyReader([wal]) as r:  # what rosbags alone makes of it
        assert sum(c.msgcount for c in r.connections) == 3 * 4308  # /imu, /attitude, /ardrone/mag
        assert sum(1 for _ in r.messages()) == 0  # but not one message comes back
    before = snapshot(wal)
    log = open_log(wal, OPTS)
    assert len(log["imu"]) == len(log["attitude"]) == 4308
    assert "write-ahead log" in log.metadata.warnings[0]
    assert "ardrone2.db3-wal" in log.metadata.warnings[0]
    assert log.metadata.source == str(wal)
    assert_unchanged(wal, before)


def test_fewer_messages_than_metadata_counts_is_a_warning(ros2_bag: Path) -> None:
    with sqlite3.connect(ros2_bag / "ardrone2.db3") as con:
        (imu_id,) = con.execute("SELECT id FROM topics WHERE name = '/imu'").fetchone()
        con.execute("DELETE FROM messages WHERE topic_id = ? AND id % 10 = 1", (imu_id,))
        (left,) = con.execute(
            "SELECT COUNT(*) FROM messages WHERE topic_id = ?", (imu_id,)
        ).fetchone()
    log = open_log(ros2_bag, OPTS)
    assert len(log["imu"]) == left < 4308
    short = f"{4308 - left} message(s) fewer than metadata.yaml declares were read "
    short += f"(/imu {left} of 4308)"  # i12's one shortfall warning per bag
    assert any(w.startswith(short) for w in log.metadata.warnings), log.metadata.warnings
    assert log.metadata.extra["topics"]["/imu"]["messages"] == 4308


# ---- the attitude stream -------------------------------------------------------------------------


def _odometry(ts: Any, ns: int, yaw: float) -> Any:
    """Wheel odometry as a ground robot's controller publishes it: level, yaw only."""
    T = ts.types
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=_quat(ts, (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))),
    )
    zero = T["geometry_msgs/msg/Twist"](linear=_vec(ts, (0, 0, 0)), angular=_vec(ts, (0, 0, 0)))
    return T["nav_msgs/msg/Odometry"](
        header=_header(ts, ns, "odom"),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=zero, covariance=np.zeros(36)),
    )


@pytest.mark.parametrize("with_orientation", [True, False])
def test_the_imus_own_orientation_wins_over_wheel_odometry(
    tmp_path: Path, ardrone_msgs: list[tuple[int, Any]], with_orientation: bool
) -> None:
    """robot_localization's test2.bag: the Jackal's odometry yaw turns at 0.14 x the gyro."""
    t, acc, gyro, q = arrays(ardrone_msgs)
    imu_msgs = [
        (int(t[i]), imu(N1, int(t[i]), acc[i], gyro[i], q[i] if with_orientation else None))
        for i in range(len(t))
    ]
    yaw = 0.14 * np.cumsum(np.r_[0.0, gyro[1:, 2] * np.diff(t) * 1e-9])  # a slipping wheel
    odom = [(int(t[i]), _odometry(N1, int(t[i]), float(yaw[i]))) for i in range(0, len(t), 2)]
    bag = write_bag1(
        tmp_path / "jackal.bag",
        {
            "/imu/data": ("sensor_msgs/msg/Imu", imu_msgs),
            "/odom": ("nav_msgs/msg/Odometry", odom),
        },
    )
    log = open_log(bag, OPTS)
    src = log.metadata.extra["attitude_source"]
    check = log.metadata.extra["gravity_self_test"]
    if with_orientation:
        assert log.metadata.topic_map["attitude"] == "/imu/data orientation (sensor_msgs/Imu)"
        assert src == {
            "topic": "/imu/data", "type": "sensor_msgs/Imu", "imu_orientation": True,
            "same_sensor_as_imu": True,
        }  # fmt: skip
        np.testing.assert_allclose(log["attitude"][["q_w", "q_x", "q_y", "q_z"]], q, atol=1e-15)
        assert any("also found /odom" in w for w in log.metadata.warnings)
        assert 0.8 < check["gyro_to_attitude_rate"] < 1.25
    else:
        assert log.metadata.topic_map["attitude"].startswith("/odom ")
        assert src["same_sensor_as_imu"] is False
        assert check["gyro_to_attitude_rate"] is None  # never a gyro against another sensor
    assert not any("gyro" in w for w in log.metadata.warnings), log.metadata.warnings


def test_an_orientation_that_never_changes_is_not_an_attitude(
    tmp_path: Path, ardrone_msgs: list[tuple[int, Any]]
) -> None:
    """imu_tools' sparkfun_razor.bag: /imu/data_raw carries the identity in every message."""
    t, acc, gyro, _ = arrays(ardrone_msgs)
    msgs = [(int(t[i]), imu(N1, int(t[i]), acc[i], gyro[i], (1, 0, 0, 0))) for i in range(len(t))]
    log = open_log(
        write_bag1(tmp_path / "raw.bag", {"/imu/data_raw": ("sensor_msgs/msg/Imu", msgs)}), OPTS
    )
    assert "attitude" not in log
    assert any("same quaternion in every message" in w for w in log.metadata.warnings)


# ---- receive times in bursts -------------------------------------------------------------------


def test_receive_times_in_bursts_use_the_header_stamps(
    tmp_path: Path, ardrone_msgs: list[tuple[int, Any]]
) -> None:
    """tilt_laser.bag: 356 Imu at 20 Hz by their stamps, received in pairs 0.7 ms apart."""
    _, acc, gyro, q = arrays(ardrone_msgs[:356])
    t0 = 1_326_899_528_468_000_000
    rng = np.random.default_rng(1)
    stamps = t0 + np.arange(356) * 50_000_000 + rng.integers(-2_000_000, 2_000_000, 356)
    # logged in pairs 0.7 ms apart, one pair per 100 ms; 11 times a backlog of 2-6 pairs
    # is held back and then logged at once (a burst behind a false gap)
    release = np.arange(178) * 100_000_000
    for k in rng.choice(np.arange(5, 170, 15), 11, replace=False):
        m = int(rng.integers(2, 7))
        release[k : k + m] = release[min(k + m, 177)]
    order = np.arange(356)
    received = t0 + 30_000_000 + release[order // 2] + (order % 2) * 700_000
    msgs = [
        (int(received[i]), imu(N1, 0, acc[i], gyro[i], q[i], "base_imu", stamp=int(stamps[i])))
        for i in range(356)
    ]
    bag = write_bag1(tmp_path / "tilt.bag", {"/imu_data": ("sensor_msgs/msg/Imu", msgs)})
    as_logged = open_log(bag, ImportOptions(progress=False, time_source="log"))
    t_log = as_logged["imu"]["t"].to_numpy()
    assert 1.0 / np.median(np.diff(t_log)) > 1000  # what the receive times say
    assert len(stream_gaps("imu", t_log)) > 0
    assert any("--time-source header" in w for w in as_logged.metadata.warnings)
    log = open_log(bag, OPTS)  # auto
    assert log.metadata.time_source == "header"
    t = log["imu"]["t"].to_numpy()
    np.testing.assert_array_equal(t, (stamps - stamps.min()) * 1e-9)
    assert 1.0 / np.median(np.diff(t)) == pytest.approx(20.0, rel=0.05)
    assert stream_gaps("imu", t) == []
    warn = next(w for w in log.metadata.warnings if w.startswith("time: "))
    assert "arrive in bursts" in warn and "header stamps of every stream are used" in warn
    assert log.metadata.conversions[0].startswith("t = header.stamp")


# ---- the IMU's mounting from /tf_static ----------------------------------------------------------


def _tf_static(ts: Any, ns: int, parent: str, child: str, q: Any, p: Any) -> Any:
    T = ts.types
    tr = T["geometry_msgs/msg/TransformStamped"](
        header=_header(ts, ns, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](translation=_vec(ts, p), rotation=_quat(ts, q)),
    )
    return T["tf2_msgs/msg/TFMessage"](transforms=[tr])


@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_the_imu_mounting_on_tf_static_is_applied(
    tmp_path: Path, ardrone_msgs: list[tuple[int, Any]], fmt: str
) -> None:
    t, acc, gyro, q = arrays(ardrone_msgs)
    # the IMU sits in imu_link, turned 90 deg about z then 180 deg about x (pins down)
    mount = Rotation.from_euler("ZX", [90, 180], degrees=True)  # q_body_imu
    mx, my, mz, mw = mount.as_quat()
    acc_s, gyro_s = mount.inv().apply(acc), mount.inv().apply(gyro)  # what the sensor reads
    q_s = (Rotation.from_quat(q[:, [1, 2, 3, 0]]) * mount).as_quat()[:, [3, 0, 1, 2]]
    ts = N1 if fmt == "bag" else H2
    msgs = [
        (int(t[i]), imu(ts, int(t[i]), acc_s[i], gyro_s[i], q_s[i], "imu_link"))
        for i in range(len(t))
    ]
    # a chain: base_link -> mount_plate (rotation) -> imu_link (identity, 2 cm up)
    t_0 = int(t[0])
    tf = [
        (t_0, _tf_static(ts, t_0, "base_link", "mount_plate", (mw, mx, my, mz), (0.1, 0, 0))),
        (t_0, _tf_static(ts, t_0, "mount_plate", "imu_link", (1, 0, 0, 0), (0, 0, 0.02))),
    ]
    topics = {"/imu": ("sensor_msgs/msg/Imu", msgs), "/tf_static": ("tf2_msgs/msg/TFMessage", tf)}
    if fmt == "bag":
        path = write_bag1(tmp_path / "mounted.bag", topics)
    else:
        from tests.flightlog.test_ros_importers import write_ros2_mcap

        path = write_ros2_mcap(tmp_path / "mounted.mcap", topics)
    log = open_log(path, OPTS)
    imu_df = log["imu"]
    np.testing.assert_allclose(imu_df[["acc_x", "acc_y", "acc_z"]], acc, atol=1e-12)
    np.testing.assert_allclose(imu_df[["gyro_x", "gyro_y", "gyro_z"]], gyro, atol=1e-12)
    got_q = log["attitude"][["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    np.testing.assert_allclose(np.abs(np.sum(got_q * q, axis=1)), 1.0, atol=1e-12)
    conv = [c for c in log.metadata.conversions if "/tf_static" in c]
    assert len(conv) == 2  # the IMU and its orientation
    assert "'imu_link'" in conv[0] and "base_link -> mount_plate -> imu_link" in conv[0]
    assert "lever arm not compensated" in conv[0]
    assert not any("gravity self-test" in w for w in log.metadata.warnings)
