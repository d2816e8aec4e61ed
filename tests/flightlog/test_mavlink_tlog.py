"""MAVLink telemetry logs as FlightLogs, against pymavlink's own reading of each real tlog.

The reference is pymavlink's ``mavlink_connection(..., dialect="ardupilotmega")``
``recv_msg()`` loop, as in ``shared/real_logs/ardupilot/SOURCES.md``: counts of
every message type (``BAD_DATA`` too), receive times, field values, mode names
(``mavutil.mode_string_v10``) and STATUSTEXT lines.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flightlog.importers import ImportOptions, detect_format, open_log
from flightlog.importers.ardupilot.tlog_scan import clock_note, on_receive_clock, receive_to_placed
from flightlog.importers.sanity import still_mask
from flightlog.log.types import FlightLog

OPTS = ImportOptions(progress=False)
TLOGS = ("dronekit-python_flight.tlog", "cuav_flight.tlog")
KEEP = (
    *("RAW_IMU", "ATTITUDE", "GLOBAL_POSITION_INT", "HEARTBEAT", "STATUSTEXT"),
    *("SERVO_OUTPUT_RAW", "SYSTEM_TIME"),
)
G0 = 9.80665


def pymavlink_read(path: Path) -> dict[str, Any]:
    from pymavlink import mavutil

    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    counts: Counter[str] = Counter()
    recs: dict[str, list[tuple[float, int, dict[str, Any], str]]] = defaultdict(list)
    while (m := conn.recv_msg()) is not None:
        kind = m.get_type()
        counts[kind] += 1
        if kind in KEEP:
            mode = mavutil.mode_string_v10(m) if kind == "HEARTBEAT" else ""
            recs[kind].append((m._timestamp, m.get_srcSystem(), m.to_dict(), mode))
    conn.close()
    return {"counts": counts, "recs": recs}


@pytest.fixture(scope="module", params=TLOGS)
def tlog(request: pytest.FixtureRequest, real_logs: Path) -> tuple[Path, FlightLog, dict[str, Any]]:
    path = real_logs / "ardupilot" / request.param
    return path, open_log(path, OPTS), pymavlink_read(path)


def test_counts_equal_pymavlink(tlog: tuple[Path, FlightLog, dict[str, Any]]) -> None:
    path, log, ref = tlog
    assert detect_format(path) == "tlog"
    assert log.metadata.extra["messages_by_type"] == dict(ref["counts"])
    assert log.metadata.extra["bad_data_packets"] == ref["counts"]["BAD_DATA"] > 0
    assert any(f"{ref['counts']['BAD_DATA']} BAD_DATA" in w for w in log.metadata.warnings)


def test_streams_are_pymavlinks_records(tlog: tuple[Path, FlightLog, dict[str, Any]]) -> None:
    _, log, ref = tlog
    sysid = log.metadata.extra["vehicle_system"]["sysid"]
    t0 = log.metadata.start_ns * 1e-9
    imu = [r for r in ref["recs"]["RAW_IMU"] if r[1] == sysid]
    assert log.metadata.topic_map["imu"] == "RAW_IMU" and len(log["imu"]) == len(imu)
    np.testing.assert_allclose(log["imu"]["t"] + t0, [r[0] for r in imu], rtol=0, atol=2e-6)
    span = imu[-1][0] - imu[0][0]
    assert float(log["imu"]["t"].iloc[-1] - log["imu"]["t"].iloc[0]) == pytest.approx(
        span, abs=2e-6
    )
    f = [r[2] for r in imu]
    # the dialect's units: mG and mrad/s; body FRD -> FLU
    np.testing.assert_allclose(log["imu"]["acc_z"], [-x["zacc"] * G0 * 1e-3 for x in f], rtol=1e-12)
    np.testing.assert_allclose(log["imu"]["gyro_y"], [-x["ygyro"] * 1e-3 for x in f], rtol=1e-12)
    att = [r[2] for r in ref["recs"]["ATTITUDE"] if r[1] == sysid]
    r_ned = Rotation.from_euler("ZYX", [[a["yaw"], a["pitch"], a["roll"]] for a in att])
    want = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]]) @ r_ned.as_matrix() @ np.diag([1, -1, -1])
    q = log["attitude"][["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    np.testing.assert_allclose(
        Rotation.from_quat(q, scalar_first=True).as_matrix(), want, atol=1e-9
    )
    gp_recs = [r for r in ref["recs"]["GLOBAL_POSITION_INT"] if r[1] == sysid]
    for role, recs in (("attitude", [r for r in ref["recs"]["ATTITUDE"] if r[1] == sysid]),
                       ("altitude", gp_recs)):  # fmt: skip
        np.testing.assert_allclose(log[role]["t"] + t0, [r[0] for r in recs], rtol=0, atol=2e-6)
    gp = [r[2] for r in gp_recs]
    np.testing.assert_allclose(log["altitude"]["z"], [g["relative_alt"] * 1e-3 for g in gp])
    np.testing.assert_allclose(log["altitude"]["z_dot"], [-g["vz"] * 1e-2 for g in gp])


def test_gravity_on_plus_z_where_still(tlog: tuple[Path, FlightLog, dict[str, Any]]) -> None:
    _, log, _ = tlog
    imu = log["imu"]
    acc = imu[["acc_x", "acc_y", "acc_z"]].to_numpy()
    still = still_mask(imu)
    sel = still if still.sum() > 20 else slice(0, 20)  # telemetry rates are low: the first samples
    assert np.linalg.norm(acc[sel], axis=1).mean() == pytest.approx(G0, rel=0.03)
    assert acc[sel, 2].mean() > 0.95 * G0 * 0.97


def test_modes_and_texts_are_pymavlinks(tlog: tuple[Path, FlightLog, dict[str, Any]]) -> None:
    _, log, ref = tlog
    sysid = log.metadata.extra["vehicle_system"]["sysid"]
    beats = [r for r in ref["recs"]["HEARTBEAT"] if r[2]["autopilot"] != 8 and r[2]["type"] != 6]
    changes = [
        b[3]
        for i, b in enumerate(beats)
        if i == 0 or b[2]["custom_mode"] != beats[i - 1][2]["custom_mode"]
    ]
    assert [e.text for e in log.events if e.kind == "mode"] == changes
    texts = [r[2]["text"] for r in ref["recs"]["STATUSTEXT"] if r[1] == sysid]
    assert [e.text for e in log.events if e.kind == "message"] == texts


def test_plane_modes_are_named_for_a_plane(real_logs: Path) -> None:
    log = open_log(real_logs / "ardupilot" / "cuav_flight.tlog", OPTS)
    assert log.metadata.extra["vehicle"] == "MAV_TYPE_FIXED_WING"
    modes = {e.text for e in log.events if e.kind == "mode"}
    assert {"FBWA", "MANUAL", "AUTO"} <= modes and "LOITER" not in modes
    copter = open_log(real_logs / "ardupilot" / "dronekit-python_flight.tlog", OPTS)
    assert {"STABILIZE", "RTL", "LOITER", "AUTO"} <= {
        e.text for e in copter.events if e.kind == "mode"
    }
    assert "controller" in copter and "controller" not in log  # a plane's outputs are no motors


def test_corrupt_timestamp_is_ignored_with_a_warning(real_logs: Path) -> None:
    log = open_log(real_logs / "ardupilot" / "cuav_flight.tlog", OPTS)
    (warn,) = [w for w in log.metadata.warnings if "corrupt tlog timestamp" in w]
    assert "record 2" in warn and "4.694e+12" in warn
    assert log.duration < 200  # not 4.7e12 s
    assert any("4.63 x as fast" in w for w in log.metadata.warnings)  # recorded at 4.6x?


def test_header_time_is_the_vehicles_clock(real_logs: Path) -> None:
    """Every stream on the vehicle's clock together, the events placed among them.

    cuav's receive clock runs 4.63x the vehicle's: one offset per stream would put
    RAW_IMU and ATTITUDE 2.35 s of vehicle time apart (each at its own median).
    """
    path = real_logs / "ardupilot" / "cuav_flight.tlog"
    log = open_log(path, ImportOptions(progress=False, time_source="header"))
    ref = pymavlink_read(path)
    sysid = log.metadata.extra["vehicle_system"]["sysid"]
    mine = {k: [r for r in v if r[1] == sysid] for k, v in ref["recs"].items()}
    usec = np.array([r[2]["time_usec"] for r in mine["RAW_IMU"]], np.int64)
    t_imu = log["imu"]["t"].to_numpy()
    np.testing.assert_allclose(np.diff(t_imu), np.diff(usec) * 1e-6, atol=1e-9)
    att_ms = np.array([r[2]["time_boot_ms"] for r in mine["ATTITUDE"]], np.int64)
    np.testing.assert_allclose(  # the attitude where the vehicle says, relative to the IMU
        log["attitude"]["t"].to_numpy() - t_imu[0], (att_ms * 1000 - usec[0]) * 1e-6, atol=1e-6
    )
    assert "time_boot_ms/time_usec" in log.metadata.conversions[0]
    # a HEARTBEAT has no clock of its own: it lands between the RAW_IMU received around it
    recv_imu = np.array([r[0] for r in mine["RAW_IMU"]])
    first_mode = next(e for e in log.events if e.kind == "mode")
    hb = next(r[0] for r in mine["HEARTBEAT"] if r[1] == sysid and r[2]["type"] != 6)
    k = int(np.searchsorted(recv_imu, hb))
    assert t_imu[k - 1] <= first_mode.t <= t_imu[k]


def test_gps_time_of_the_first_sample_and_a_replayed_tlog(
    tlog: tuple[Path, FlightLog, dict[str, Any]],
) -> None:
    """The vehicle's GPS time (pymavlink's SYSTEM_TIME fields) against the receive clock.

    dronekit's ground station clock agrees with it (0.16 s); cuav's tlog was
    recorded on 2016-11-12 from a flight that GPS dates 2016-09-07.
    """
    _, log, ref = tlog
    sysid = log.metadata.extra["vehicle_system"]["sysid"]
    imu = next(r for r in ref["recs"]["RAW_IMU"] if r[1] == sysid)
    st = next(r[2] for r in ref["recs"]["SYSTEM_TIME"] if r[1] == sysid and r[2]["time_unix_usec"])
    gps_s = (st["time_unix_usec"] - st["time_boot_ms"] * 1000 + imu[2]["time_usec"]) * 1e-6
    want = datetime.fromtimestamp(gps_s, tz=UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
    assert log.metadata.extra["gps_time_of_first_imu_sample"] == want
    warned = [w for w in log.metadata.warnings if "GPS time (SYSTEM_TIME)" in w]
    if abs(imu[0] - gps_s) < 60:
        assert not warned and want.startswith("2015-07-05 00:26:45")
    else:
        assert want.startswith("2016-09-07 00:14:08") and "67.0 days before" in warned[0]


def test_receive_clock_helpers() -> None:
    boot = np.r_[np.arange(0, 10_000_000, 100_000), np.arange(0, 5_000_000, 100_000)]
    log_us = np.r_[np.arange(100) * 100_000 + 7_000_000, np.arange(50) * 100_000 + 30_000_000]
    placed = on_receive_clock({"imu": (boot.astype(np.int64), log_us.astype(np.int64))})
    np.testing.assert_array_equal(placed["imu"], log_us)  # one offset per boot, the reboot found
    assert clock_note(boot[:100].astype(np.int64), log_us[:100].astype(np.int64)) == ""
    burst = log_us[:100].copy()
    burst[1::2] = burst[::2] + 700  # pairs 0.7 ms apart
    assert "bursts" in clock_note(boot[:100].astype(np.int64), burst.astype(np.int64))


def test_receive_clock_at_another_speed_keeps_the_streams_together() -> None:
    """A receive clock at 1/4 of the vehicle's speed, two streams, a reboot of both."""
    a = np.r_[np.arange(0, 10_000_000, 100_000), np.arange(0, 6_000_000, 100_000)]
    b = np.r_[np.arange(50_000, 4_000_000, 500_000), np.arange(50_000, 6_000_000, 500_000)]
    boots_a = np.r_[np.zeros(100), np.ones(60)].astype(int)
    boots_b = np.r_[np.zeros(8), np.ones(12)].astype(int)
    start = np.array([1_000_000_000_000, 1_000_100_000_000])  # receive time of each boot
    recv_a, recv_b = start[boots_a] + a // 4, start[boots_b] + b // 4
    placed = on_receive_clock({"a": (a, recv_a), "b": (b, recv_b)})
    for boot in (0, 1):  # within a boot, both streams shifted by one offset: vehicle time kept
        off_a = np.unique(placed["a"][boots_a == boot] - a[boots_a == boot])
        off_b = np.unique(placed["b"][boots_b == boot] - b[boots_b == boot])
        assert len(off_a) == 1 and off_a.tolist() == off_b.tolist()
    place = receive_to_placed({"a": (a, recv_a), "b": (b, recv_b)}, placed)
    mid = (recv_a[10] + recv_a[11]) // 2  # halfway between two records: halfway in vehicle time
    assert place(np.array([mid]))[0] == (placed["a"][10] + placed["a"][11]) // 2
    before = recv_a[0] - 1_000  # before the first record: the receive clock's own steps
    assert place(np.array([before]))[0] == placed["a"][0] - 1_000
