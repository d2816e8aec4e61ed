"""The batched fixed-block decoder against the generic decoders (QuaternionStamped, Imu)."""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from mcap.records import Schema
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import flightlog.importers.mcap.importer as mcap_importer
import flightlog.importers.ros.fixedblock as fixedblock
import flightlog.importers.ros.wiring as bag_wiring
from flightlog.importers import ImportOptions, open_log
from flightlog.importers.mcap.importer import decoder_for
from flightlog.importers.ros.decode import EXTRACTORS, header_ns
from flightlog.importers.ros.fixedblock import (
    IMU,
    ODOMETRY,
    POSE_STAMPED,
    QUATERNION_STAMPED,
    FastDecode,
    decode_batch,
    fast_decode,
)
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogMetadata, make_stream
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter, Ros2BagWriter

QS = "geometry_msgs/msg/QuaternionStamped"
OPTS = ImportOptions(progress=False)
H2 = get_typestore(Stores.ROS2_HUMBLE)
N1 = get_typestore(Stores.ROS1_NOETIC)
T0 = 1_700_000_000_000_000_000
SPECIAL = [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1e308]


def quat_msgs(ts: Any, n: int, seed: int = 0) -> list[Any]:
    """Random QuaternionStamped messages: frame_ids of 0-20 bytes (some UTF-8), odd values."""
    T, ros1 = ts.types, "seq" in ts.types["std_msgs/msg/Header"].__dataclass_fields__
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        frame = "é" * int(rng.integers(0, 4)) if i % 5 == 0 else "f" * int(rng.integers(0, 21))
        q = rng.normal(size=4)
        if i % 7 == 0:
            q[rng.integers(0, 4)] = SPECIAL[i % len(SPECIAL)]
        # ROS 1 secs are uint32, but rosbags reads them as int32: agree below 2**31 only
        sec = int(rng.integers(0 if ros1 else -(2**31), 2**31))
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(rng.integers(0, 10**9)))
        head = {"seq": i} if ros1 else {}
        out.append(
            T[QS](
                header=T["std_msgs/msg/Header"](**head, stamp=stamp, frame_id=frame),
                quaternion=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
            )
        )
    return out


def schema(ros1: bool, text: str | None = None) -> Schema:
    ts = N1 if ros1 else H2
    text = text or ts.generate_msgdef(QS, ros_version=1 if ros1 else 2)[0]
    return Schema(1, text.encode(), "ros1msg" if ros1 else "ros2msg", QS)


def generic_rows(decode: Any, raw: list[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """(stamps, rows) the generic path gives: decode, then the ``quat`` extractor."""
    msgs = [decode(r) for r in raw]
    return (
        np.array([header_ns(m) for m in msgs], np.int64),
        np.array([EXTRACTORS["quat"](m) for m in msgs]),
    )


@pytest.mark.parametrize("ros1", [False, True], ids=["cdr", "ros1"])
def test_quaternion_stamped_batch_equals_generic_decoders(ros1: bool) -> None:
    ts = N1 if ros1 else H2
    msgs = quat_msgs(ts, 500, seed=int(ros1))
    raw = [bytes(ts.serialize_ros1(m, QS) if ros1 else ts.serialize_cdr(m, QS)) for m in msgs]
    assert len({len(r) for r in raw}) > 3  # several paddings / lengths in one batch
    found = decoder_for("ros1" if ros1 else "cdr", schema(ros1))
    assert found is not None
    mcap_decode, fast = found
    assert fast == FastDecode(QUATERNION_STAMPED, "ros1" if ros1 else "cdr")
    stamps, rows, ok = decode_batch(raw, fast)
    assert ok.all()
    # ros1: rosbags (the MCAP importer's ROS 1 factory); cdr: mcap-ros2-support and rosbags
    decoders = [mcap_decode] if ros1 else [mcap_decode, lambda d: H2.deserialize_cdr(d, QS)]
    for decode in decoders:
        ref_stamps, ref_rows = generic_rows(decode, raw)
        np.testing.assert_array_equal(stamps, ref_stamps)
        assert rows.shape == ref_rows.shape == (500, 5)
        np.testing.assert_array_equal(rows.view(np.uint64), ref_rows.view(np.uint64))  # bitwise


def test_hashes_are_those_of_the_standard_definitions() -> None:
    for block in (IMU, QUATERNION_STAMPED, POSE_STAMPED, ODOMETRY):
        for store in (Stores.ROS2_FOXY, Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY):
            assert get_typestore(store).hash_rihs01(block.msgtype) == block.rihs01
        assert N1.generate_msgdef(block.msgtype, ros_version=1)[1] == block.md5
        assert fast_decode(block.msgtype, block.rihs01) == FastDecode(block, "cdr")
        assert fast_decode(block.msgtype.replace("/msg/", "/"), block.md5) == FastDecode(
            block, "ros1"
        )
        assert fast_decode(block.msgtype, "RIHS01_" + "0" * 64) is None
    assert fast_decode("geometry_msgs/msg/PoseStamped", QUATERNION_STAMPED.rihs01) is None


def _frame(rng: np.random.Generator, i: int) -> str:
    return "é" * int(rng.integers(0, 4)) if i % 5 == 0 else "f" * int(rng.integers(0, 21))


def pose_odom_msgs(ts: Any, msgtype: str, n: int, seed: int = 0) -> list[Any]:
    """Random PoseStamped or Odometry messages: frame_ids and child_frame_ids of 0-20 bytes
    (some UTF-8), odd values in every field."""
    T, ros1 = ts.types, "seq" in ts.types["std_msgs/msg/Header"].__dataclass_fields__
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        v = rng.normal(size=13)
        if i % 7 == 0:
            v[rng.integers(0, 13)] = SPECIAL[i % len(SPECIAL)]
        sec = int(rng.integers(0 if ros1 else -(2**31), 2**31))
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(rng.integers(0, 10**9)))
        head = {"seq": i} if ros1 else {}
        header = T["std_msgs/msg/Header"](**head, stamp=stamp, frame_id=_frame(rng, i))
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=v[0], y=v[1], z=v[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=v[3], y=v[4], z=v[5], w=v[6]),
        )
        if msgtype.endswith("PoseStamped"):
            out.append(T[msgtype](header=header, pose=pose))
            continue
        vec = T["geometry_msgs/msg/Vector3"]
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=v[7], y=v[8], z=v[9]),
                                             angular=vec(x=v[10], y=v[11], z=v[12]))  # fmt: skip
        cov = rng.normal(size=(2, 36))
        out.append(
            T[msgtype](
                header=header,
                child_frame_id=_frame(rng, i + 2),
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov[0]),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov[1]),
            )
        )
    return out


@pytest.mark.parametrize("ros1", [False, True], ids=["cdr", "ros1"])
@pytest.mark.parametrize("block", [POSE_STAMPED, ODOMETRY], ids=["pose", "odometry"])
def test_pose_and_odometry_batches_equal_generic_decoders(ros1: bool, block: Any) -> None:
    ts, msgtype = (N1 if ros1 else H2), block.msgtype
    msgs = pose_odom_msgs(ts, msgtype, 400, seed=int(ros1))
    raw = [bytes(ts.serialize_ros1(m, msgtype) if ros1 else ts.serialize_cdr(m, msgtype))
           for m in msgs]  # fmt: skip
    assert len({len(r) for r in raw}) > 3  # several paddings / lengths in one batch
    text = ts.generate_msgdef(msgtype, ros_version=1 if ros1 else 2)[0]
    kind = "ros1msg" if ros1 else "ros2msg"
    found = decoder_for("ros1" if ros1 else "cdr", Schema(1, text.encode(), kind, msgtype))
    assert found is not None
    mcap_decode, fast = found
    assert fast == FastDecode(block, "ros1" if ros1 else "cdr")
    stamps, rows, ok = decode_batch(raw, fast)
    assert ok.all()
    rosbags = (lambda d: N1.deserialize_ros1(d, msgtype)) if ros1 else (
        lambda d: H2.deserialize_cdr(d, msgtype))  # fmt: skip
    for decode in (mcap_decode, rosbags):
        decoded = [decode(r) for r in raw]
        ref_rows = np.array([EXTRACTORS[block.kind](m) for m in decoded])
        np.testing.assert_array_equal(stamps, [header_ns(m) for m in decoded])
        assert rows.shape == ref_rows.shape == (400, block.width)
        np.testing.assert_array_equal(rows.view(np.uint64), ref_rows.view(np.uint64))  # bitwise
    # a payload cut inside the child_frame_id, or one byte short: decoded generically
    bad = [raw[0][: 16 + 8], raw[1][:-1], *raw[2:10]]
    _, _, ok = decode_batch(bad, fast)
    assert not ok[0] and not ok[1] and ok[2:].all()


def small_log(seconds: float = 3.0) -> FlightLog:
    base = synthetic_throw(rate=500.0, noise=0.02, seed=3)
    base = base[base.t < seconds]
    t = base.t.to_numpy()
    imu = make_stream(
        t, **{c: base[c].to_numpy() for c in base.columns if c[:4] in ("acc_", "gyro")}
    )
    att = make_stream(
        t[1::2], **{c: base[c].to_numpy()[1::2] for c in ("q_w", "q_x", "q_y", "q_z")}
    )
    meta = LogMetadata(source="", format="memory", start_ns=T0)
    return FlightLog({"imu": imu, "attitude": att}, meta)


@pytest.mark.parametrize(
    ("writer", "name"),
    [
        (McapWriter(), "a.mcap"),
        (Ros1BagWriter(), "a.bag"),
        (Ros2BagWriter("sqlite3"), "a2"),
        (Ros2BagWriter("mcap"), "a3"),
    ],
    ids=["mcap", "ros1", "ros2-sqlite3", "ros2-mcap"],
)
def test_written_file_imports_as_with_the_generic_decoder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, writer: Any, name: str
) -> None:
    """Our writers' files: the fast path is taken for both streams and changes nothing."""
    path = writer.write(small_log(), tmp_path / name)
    batched: Counter[str] = Counter()
    real = fixedblock.decode_matrix  # what every batch (lists of payloads, blocks) goes through

    def spy(payloads: Any, fast: FastDecode) -> Any:
        out = real(payloads, fast)
        batched[fast.block.kind] += int(out[2].sum())
        return out

    monkeypatch.setattr(fixedblock, "decode_matrix", spy)
    fast = open_log(path, OPTS)
    assert batched == {"imu": len(fast["imu"]), "quat": len(fast["attitude"])}
    monkeypatch.undo()

    real_handler = mcap_importer.raw_handler

    def generic(sink: Any, decode: Any, fast: Any) -> Any:
        return real_handler(sink, decode, None)

    monkeypatch.setattr(mcap_importer, "raw_handler", generic)
    monkeypatch.setattr(bag_wiring, "raw_handler", generic)  # the bags' handlers
    slow = open_log(path, OPTS)
    assert set(fast.streams) == set(slow.streams) == {"imu", "attitude"}
    for role in fast.streams:
        pd.testing.assert_frame_equal(fast[role], slow[role], check_exact=True)
    assert fast.metadata.conversions == slow.metadata.conversions
    assert fast.metadata.warnings == slow.metadata.warnings
    assert fast.metadata.start_ns == slow.metadata.start_ns


def write_mcap(path: Path, sch: Schema, payloads: list[bytes], dt_ns: int = 10_000_000) -> Path:
    """One ``/attitude`` channel of ``payloads``, one every ``dt_ns``."""
    from mcap.writer import Writer

    with path.open("wb") as fh:
        w = Writer(fh, chunk_size=2048)
        w.start(profile="ros2", library="test")
        sid = w.register_schema(sch.name, sch.encoding, sch.data)
        cid = w.register_channel("/attitude", "cdr", sid)
        for i, data in enumerate(payloads):
            ns = T0 + i * dt_ns
            w.add_message(cid, log_time=ns, data=data, publish_time=ns)
        w.finish()
    return path


def test_big_endian_quaternion_falls_back_in_place(tmp_path: Path) -> None:
    msgs = quat_msgs(H2, 60, seed=5)
    for m in msgs:  # unit quaternions, so the import keeps them as they are
        q = m.quaternion
        q.x, q.y, q.z, q.w = 0.0, 0.0, 0.0, 1.0
        m.header.stamp.sec, m.header.stamp.nanosec = T0 // 10**9, 0
    raw = [bytes(H2.serialize_cdr(m, QS, little_endian=i % 2 == 0)) for i, m in enumerate(msgs)]
    *_, ok = decode_batch(raw, FastDecode(QUATERNION_STAMPED, "cdr"))
    np.testing.assert_array_equal(ok, np.arange(60) % 2 == 0)
    log = open_log(write_mcap(tmp_path / "be.mcap", schema(False), raw), OPTS)
    assert len(log["attitude"]) == 60
    np.testing.assert_allclose(log["attitude"]["t"], np.arange(60) * 0.01, rtol=0, atol=1e-12)


def test_nonstandard_definition_is_decoded_generically(tmp_path: Path) -> None:
    """Same byte layout, other meaning (w first): the hash check keeps it off the fast path."""
    text = H2.generate_msgdef(QS, ros_version=2)[0].replace(
        "float64 x\nfloat64 y\nfloat64 z\nfloat64 w", "float64 w\nfloat64 x\nfloat64 y\nfloat64 z"
    )
    custom = get_typestore(Stores.EMPTY)
    custom.register(get_types_from_msg(text, QS))
    assert custom.hash_rihs01(QS) != QUATERNION_STAMPED.rihs01
    found = decoder_for("cdr", schema(False, text))
    assert found is not None and found[1] is None
    rng = np.random.default_rng(9)
    q = rng.normal(size=(40, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    q[:, 0] = np.abs(q[:, 0])  # w >= 0: the import keeps the sign as it is
    T = H2.types
    stamp = T["builtin_interfaces/msg/Time"](sec=T0 // 10**9, nanosec=0)
    raw = [  # bytes in (w, x, y, z) order, as the custom definition says
        bytes(
            H2.serialize_cdr(
                T[QS](
                    header=T["std_msgs/msg/Header"](stamp=stamp, frame_id="world"),
                    quaternion=T["geometry_msgs/msg/Quaternion"](x=w, y=x, z=y, w=z),
                ),
                QS,
            )
        )
        for w, x, y, z in q
    ]
    log = open_log(write_mcap(tmp_path / "custom.mcap", schema(False, text), raw), OPTS)
    np.testing.assert_allclose(
        log["attitude"][["q_w", "q_x", "q_y", "q_z"]].to_numpy(), q, rtol=0, atol=1e-15
    )
