"""PX4 ULog importer: frame conversion checked against scipy, real logs checked physically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.importers import ImportOptions, detect_format, open_log
from flightlog.importers.frames import frd_to_flu, ned_frd_to_enu_flu, ned_to_enu, rotate_vectors
from flightlog.importers.sanity import still_mask
from flightlog.importers.ulog.importer import IMPORTER, truncated_bytes
from flightlog.log.types import FlightLog

# Independent construction: the axis permutations as matrices, v_enu = M_ENU_NED v_ned and
# v_frd = M_FRD_FLU v_flu, so R_enu_flu = M_ENU_NED R_ned_frd M_FRD_FLU.
M_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
M_FRD_FLU = np.diag([1.0, -1.0, -1.0])


def _wxyz(r: Rotation) -> np.ndarray:
    return r.as_quat()[:, [3, 0, 1, 2]]


def _same_rotation(qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """|<qa, qb>|: 1 where the two unit quaternions are the same rotation (either sign)."""
    return np.abs(np.sum(qa * qb, axis=1))


def test_attitude_conversion_matches_scipy_matrices() -> None:
    r_ned_frd = Rotation.random(500, random_state=1)
    expected = Rotation.from_matrix(M_ENU_NED @ r_ned_frd.as_matrix() @ M_FRD_FLU)
    got = ned_frd_to_enu_flu(_wxyz(r_ned_frd))
    assert np.allclose(_same_rotation(got, _wxyz(expected)), 1.0, atol=1e-12)
    # and the converted attitude maps converted body vectors to converted world vectors
    v_frd = np.random.default_rng(2).normal(size=(500, 3))
    v_ned = r_ned_frd.apply(v_frd)
    assert np.allclose(rotate_vectors(got, frd_to_flu(v_frd)), ned_to_enu(v_ned), atol=1e-12)


def test_level_north_facing_vehicle() -> None:
    # PX4 identity: nose north, level.  In ENU/FLU that is yaw +90 deg (x points north).
    q = ned_frd_to_enu_flu(np.array([[1.0, 0.0, 0.0, 0.0]]))
    yaw = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_euler("ZYX", degrees=True)[0]
    assert yaw == pytest.approx([90.0, 0.0, 0.0], abs=1e-9)


def test_sniff_by_magic(tmp_path: Path) -> None:
    good = tmp_path / "x.bin"
    good.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8))
    assert IMPORTER.sniff(good)
    bad = tmp_path / "y.ulg"
    bad.write_bytes(b"ULog\x01\x12\x34\x01" + bytes(8))
    assert not IMPORTER.sniff(bad)
    assert detect_format(good) == "ulog"


def test_garbage_after_the_magic_is_a_format_error(tmp_path: Path) -> None:
    path = tmp_path / "noise.ulg"
    path.write_bytes(b"ULog\x01\x12\x35\x01" + np.random.default_rng(0).bytes(4000))
    with pytest.raises(LogFormatError, match=r"noise.ulg"):
        open_log(path)


def _still_parts(log: FlightLog) -> tuple[np.ndarray, np.ndarray]:
    """Still IMU samples' specific force and the attitude held at them."""
    imu, att = log["imu"], log["attitude"]
    idx = np.searchsorted(att["t"].to_numpy(), imu["t"].to_numpy(), side="right") - 1
    still = still_mask(imu) & (idx >= 0)
    acc = imu[["acc_x", "acc_y", "acc_z"]].to_numpy()[still]
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy()[idx[still]]
    return acc, q


@pytest.mark.parametrize(
    ("name", "counts", "still_s"),
    [
        ("test.ulg", {"imu": 1737, "attitude": 113, "altitude": 91, "pilot": 46}, 1.0),
        ("sample.ulg", {"imu": 17070, "attitude": 6461, "altitude": 678}, 55.0),
    ],
)
def test_real_ulog_gravity_and_attitude(
    real_logs: Path, name: str, counts: dict[str, int], still_s: float
) -> None:
    log = open_log(real_logs / name, ImportOptions(progress=False))
    assert {r: len(df) for r, df in log.streams.items()} == counts
    assert any("FRD -> FLU" in c for c in log.metadata.conversions)
    assert any("Q_ENU_NED (x) q (x) Q_FRD_FLU" in c for c in log.metadata.conversions)
    acc, q = _still_parts(log)
    assert len(acc) / 200.0 > still_s  # seconds of still data (>= 200 Hz)
    # still on a (nearly) level bench: +9.6..9.8 on body z after the FRD -> FLU flip
    assert 9.55 < np.median(acc[:, 2]) < 9.85
    assert 9.6 < np.median(np.linalg.norm(acc, axis=1)) < 9.9
    # the attitude's up axis agrees with the accelerometer's direction on still parts
    up_body = rotate_vectors(q, np.tile([0.0, 0.0, 1.0], (len(q), 1)), inverse=True)
    cos = np.sum(up_body * acc, axis=1) / np.linalg.norm(acc, axis=1)
    angle = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    assert np.percentile(angle, 95) < 3.0
    check = log.metadata.extra["gravity_self_test"]
    assert check["warnings"] == []
    assert check["world_z"] == pytest.approx(9.75, abs=0.1)
    assert check["gyro_to_attitude_rate"] == pytest.approx(1.0, abs=0.05)


def test_test_ulg_details(real_logs: Path) -> None:
    log = open_log(real_logs / "test.ulg", ImportOptions(progress=False))
    md = log.metadata
    assert md.format == "ulog"
    assert md.topic_map["imu"] == "sensor_combined:0"
    # GPS UTC: the on-board log name is 2023-10-31/07_42_40.ulg
    assert md.start_ns // 10**9 == pytest.approx(1698738160, abs=2)
    assert any("accelerometer_clipping set in 2" in w for w in md.warnings)
    # hops of less than 0.2 m: NED z -0.07..+0.12 is ENU -0.12..+0.07
    z = log["altitude"]["z"]
    assert -0.13 < z.min() < -0.10 and 0.05 < z.max() < 0.09
    assert log.duration == pytest.approx(8.94, abs=0.05)
    pilot = log["pilot"]
    assert pilot["throttle"].max() == pytest.approx(0.47, abs=0.01)
    assert np.allclose(
        np.linalg.norm(pilot[["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z"]], axis=1), 1
    )
    # the logged messages are the log's events, on its clock (SOURCES.md: takeoff at 4.97 s
    # and 8.22 s boot time); pyulog's own count
    from pyulog import ULog

    assert len(log.events) == len(ULog(str(real_logs / "test.ulg")).logged_messages) == 14
    boot = md.extra["boot_time_at_t0_s"]
    takeoff = [e.t + boot for e in log.events if e.text == "[commander] Takeoff detected"]
    assert takeoff == pytest.approx([4.97, 8.22], abs=0.01)
    assert {e.kind for e in log.events} == {"message"}
    battery = next(e for e in log.events if "Dangerous battery" in e.text)
    assert battery.code == 3  # error (syslog severity; PX4 writes the digit '3')


def test_sample_ulg_dropouts_and_dist_bottom(real_logs: Path) -> None:
    log = open_log(real_logs / "sample.ulg", ImportOptions(progress=False))
    assert any("4 logging dropout(s)" in w for w in log.metadata.warnings)
    assert log.metadata.start_ns == 0  # no GPS in this log
    assert 0.08 < -log["altitude"]["z"].mean() < 0.12  # NED z 0.09..0.11 m
    opts = ImportOptions(topics={"altitude": "vehicle_local_position.dist_bottom"}, progress=False)
    alt = open_log(real_logs / "sample.ulg", opts)
    assert alt.metadata.topic_map["altitude"] == "vehicle_local_position:0.dist_bottom"
    assert alt["altitude"]["z"].between(-0.03, 0.01).all()  # dist_bottom -0.02..0.00 m


def test_named_topic_that_is_absent(real_logs: Path) -> None:
    opts = ImportOptions(topics={"attitude": "vehicle_attitude_groundtruth"}, progress=False)
    with pytest.raises(MissingStreamError, match=r"vehicle_attitude_groundtruth.*not in the log"):
        open_log(real_logs / "test.ulg", opts)


def test_truncated_ulog_keeps_what_is_intact(real_logs: Path, tmp_path: Path) -> None:
    cut = tmp_path / "cut.ulg"
    cut.write_bytes((real_logs / "test.ulg").read_bytes()[:200_000])
    assert truncated_bytes(real_logs / "test.ulg") == 0
    assert truncated_bytes(cut) > 0
    log = open_log(cut, ImportOptions(progress=False))
    assert 0 < len(log["imu"]) < 1737
    assert any("looks truncated" in w for w in log.metadata.warnings)


def test_header_time_source_uses_timestamp_sample(real_logs: Path) -> None:
    log_t = open_log(real_logs / "test.ulg", ImportOptions(progress=False))
    hdr = open_log(real_logs / "test.ulg", ImportOptions(time_source="header", progress=False))
    assert hdr.metadata.time_source == "header"
    # vehicle_attitude has timestamp_sample (a little before publication); sensor_combined has not
    lag = (log_t["attitude"]["t"] - hdr["attitude"]["t"]).to_numpy()
    shift = float(log_t["imu"]["t"].iloc[0] - hdr["imu"]["t"].iloc[0])
    assert np.all(lag - shift >= 0) and 0 < np.median(lag - shift) < 0.01


def test_pilot_reference_matches_px4_attitude_setpoint(real_logs: Path) -> None:
    """Stabilised mode: PX4's own vehicle_attitude_setpoint is the sticks times MPC_MAN_TILT_MAX."""
    from pyulog import ULog

    from controller.quaternion import euler_zyx_array

    path = real_logs / "test.ulg"
    log = open_log(path, ImportOptions(progress=False))
    sp = ULog(str(path), message_name_filter_list=["vehicle_attitude_setpoint"])
    d = sp.get_dataset("vehicle_attitude_setpoint").data
    t = d["timestamp"] * 1e-6 - log.metadata.extra["boot_time_at_t0_s"]
    q_sp = ned_frd_to_enu_flu(np.column_stack([d[f"q_d[{i}]"] for i in range(4)]))
    pilot = log["pilot"]
    q_usr = pilot[["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z"]].to_numpy()
    roll_usr, pitch_usr, _ = np.degrees(euler_zyx_array(q_usr)).T
    roll_sp, pitch_sp, _ = np.degrees(euler_zyx_array(q_sp)).T
    # the two topics are published asynchronously: compare each setpoint with the stick
    # samples just before and just after it, and keep the closer one
    i = np.clip(np.searchsorted(pilot["t"].to_numpy(), t), 1, len(pilot) - 1)
    err = np.minimum(np.abs(roll_usr[i - 1] - roll_sp), np.abs(roll_usr[i] - roll_sp))
    flying = t > pilot["t"].iloc[0] + 0.5  # the first setpoints are the landed (zero) ones
    assert roll_sp.max() > 4.0  # the pilot rolled right by about 5 deg once
    assert np.median(err[flying]) < 0.01  # the same formula: equal when the sticks match
    # (the stick topic is logged at 5 Hz, the setpoint at 20 Hz from faster, smoothed sticks:
    # in between they differ by up to a few degrees, but sign and scale agree)
    assert np.corrcoef(roll_usr[i], roll_sp)[0, 1] > 0.8
    pitch = np.minimum(np.abs(pitch_usr[i - 1] - pitch_sp), np.abs(pitch_usr[i] - pitch_sp))
    assert pitch.max() < 0.5
