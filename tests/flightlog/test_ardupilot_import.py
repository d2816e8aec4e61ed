"""ArduPilot DataFlash logs as FlightLogs: streams, frames, units, events, metadata.

References: pymavlink's ``DFReader`` for every value, time, mode name, message
and parameter; scipy for the frame conversion of the attitude; gravity for the
accelerometer's sign and unit; a made Throw-mode log (records written with
``struct``) whose values are known by construction.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from flightlog.errors import MissingStreamError
from flightlog.importers import ImportOptions, detect_format, open_log
from flightlog.importers.sanity import still_mask
from flightlog.log.types import STREAM_COLUMNS, FlightLog
from flightlog.run.replay import replay_log
from flightlog.writers import write_log
from tests.flightlog.dataflash_synth import throw_log
from tests.flightlog.dataflash_text import bin_to_text
from tests.hostile.harness import assert_clean_failure, run_cli

OPTS = ImportOptions(progress=False)
WITH_IMU = ("dronekit-la-testdata_log171.bin", "ADGFuzz_sitl_copter_00000001.BIN")
ALL = (*WITH_IMU, "diaven-LogAnalyzer_sample01.bin")
R_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
R_FRD_FLU = np.diag([1.0, -1.0, -1.0])


def reference(path: Path, kinds: set[str]) -> dict[str, Any]:
    """pymavlink's records of ``kinds`` (fields, boot time), mode names, MSG texts, params."""
    from pymavlink import DFReader

    r = DFReader.DFReader_binary(str(path))
    out: dict[str, Any] = {k: [] for k in kinds}
    modes: list[str] = []
    while (m := r.recv_msg()) is not None:
        kind = m.get_type()
        if kind in kinds:
            out[kind].append(({c: getattr(m, c) for c in m.get_fieldnames()}, m._timestamp))
        if kind == "MODE":
            modes.append(r.flightmode)
    out["modes"], out["params"], out["base"] = modes, dict(r.params), r.clock.timebase
    r.close()
    return out


def records_of(path: Path, label: str, instance: str) -> tuple[list[Any], float]:
    """pymavlink's (fields, time) records of a source label (``IMU[0]``, ``ATT``), its time base."""
    kind = label.split("[")[0]
    ref = reference(path, {kind})
    recs = [(f, t) for f, t in ref[kind] if "[" not in label or f[instance] == int(label[-2])]
    return recs, float(ref["base"])


@pytest.fixture(scope="module", params=ALL)
def real(request: pytest.FixtureRequest, real_logs: Path) -> tuple[Path, FlightLog]:
    path = real_logs / "ardupilot" / request.param
    return path, open_log(path, OPTS)


def test_contract_time_columns_gravity_metadata(real: tuple[Path, FlightLog]) -> None:
    path, log = real
    assert detect_format(path) == "dataflash"
    assert min(float(df["t"].iloc[0]) for df in log.streams.values()) == 0.0
    for role, df in log.streams.items():
        t = df["t"].to_numpy()
        assert np.all(np.diff(t) >= 0), role
        assert list(df.columns[: len(STREAM_COLUMNS[role]) + 1]) == ["t", *STREAM_COLUMNS[role]]
        assert all(df[c].dtype == np.float64 for c in df.columns), role
        assert log.metadata.topic_map[role]
        assert any(c.startswith(f"{role}:") for c in log.metadata.conversions), role
    md = log.metadata
    assert md.format == "dataflash" and md.source == str(path) and md.time_source == "log"
    assert md.start_ns > 1_400_000_000 * 10**9  # every file has a GPS fix
    assert md.extra["parameters"] and md.extra["messages_by_type"]["FMT"] > 0
    if "imu" in log:
        imu = log["imu"]
        still = still_mask(imu)
        assert still.sum() > 100
        acc = imu.loc[still, ["acc_x", "acc_y", "acc_z"]].to_numpy()
        # specific force, up in FLU; log171's primary IMU reads 9.59 at rest (its third 9.16)
        assert np.linalg.norm(acc, axis=1).mean() == pytest.approx(9.80665, rel=0.03)
        assert acc[:, 2].mean() > 0.95 * np.linalg.norm(acc.mean(axis=0))
        assert md.extra["imu_choice"]


@pytest.mark.parametrize("name", WITH_IMU)
def test_imu_is_pymavlinks_values_in_flu(real_logs: Path, name: str) -> None:
    path = real_logs / "ardupilot" / name
    log = open_log(path, OPTS)
    recs, base = records_of(path, log.metadata.topic_map["imu"], "I")
    imu = log["imu"]
    assert len(imu) == len(recs)
    for col, (src, sign) in {
        "acc_x": ("AccX", 1), "acc_y": ("AccY", -1), "acc_z": ("AccZ", -1),
        "gyro_x": ("GyrX", 1), "gyro_y": ("GyrY", -1), "gyro_z": ("GyrZ", -1),
    }.items():  # fmt: skip
        np.testing.assert_array_equal(imu[col].to_numpy(), [sign * f[src] for f, _ in recs])
    boot = np.array([t for _, t in recs]) - base
    t0 = log.metadata.extra["boot_time_at_t0_s"]
    np.testing.assert_allclose(imu["t"].to_numpy(), boot - t0, atol=1e-6)


@pytest.mark.parametrize("name", WITH_IMU)
def test_attitude_frames_against_scipy(real_logs: Path, name: str) -> None:
    path = real_logs / "ardupilot" / name
    log = open_log(path, OPTS)
    kind = log.metadata.topic_map["attitude"].split("[")[0]
    recs = [f for f, _ in records_of(path, log.metadata.topic_map["attitude"], "C")[0]]
    if kind == "ATT":
        r_ned = Rotation.from_euler(
            "ZYX", [[f["Yaw"], f["Pitch"], f["Roll"]] for f in recs], degrees=True
        )
    else:
        r_ned = Rotation.from_quat(
            [[f[f"Q{i}"] for i in range(1, 5)] for f in recs], scalar_first=True
        )
    want = R_ENU_NED @ r_ned.as_matrix() @ R_FRD_FLU
    q = log["attitude"][["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    got = Rotation.from_quat(q, scalar_first=True).as_matrix()
    assert len(got) == len(want)
    np.testing.assert_allclose(got, want, atol=1e-6)


def test_events_modes_messages_params_are_pymavlinks(real: tuple[Path, FlightLog]) -> None:
    path, log = real
    ref = reference(path, {"MSG"})
    modes = [e.text for e in log.events if e.kind == "mode"]
    assert modes == ref["modes"] and modes
    texts = [e.text for e in log.events if e.kind == "message"]
    assert texts == [f["Message"] for f, _ in ref["MSG"]]
    assert log.metadata.extra["parameters"] == pytest.approx(ref["params"])
    t = [e.t for e in log.events]
    assert t == sorted(t)


def test_diaven_has_no_imu_and_says_why(real_logs: Path) -> None:
    path = real_logs / "ardupilot" / "diaven-LogAnalyzer_sample01.bin"
    log = open_log(path, OPTS)
    assert "imu" not in log and "altitude" in log
    assert any("LOG_BITMASK = 148340" in w for w in log.metadata.warnings)
    assert [e.text for e in log.events if e.kind == "mode"][:3] == [
        "STABILIZE",
        "ALT_HOLD",
        "POSHOLD",
    ]
    info = run_cli(["info", path])
    assert info.code == 0 and "POSHOLD" in info.stdout, info.stderr
    result = run_cli(["replay", path])
    assert_clean_failure(result, path, "no IMU records")
    assert "LOG_BITMASK" in result.lines()[0]


def test_old_log_imu_choice_and_overrides(real_logs: Path) -> None:
    path = real_logs / "ardupilot" / "dronekit-la-testdata_log171.bin"
    log = open_log(path, OPTS)
    assert log.metadata.topic_map["imu"] == "IMU"
    assert log.metadata.extra["imu_instances"] == {"IMU": 11916, "IMU2": 11916, "IMU3": 11916}
    assert "TimeMS" in log.metadata.conversions[0]
    other = open_log(
        path, ImportOptions(progress=False, topics={"imu": "IMU3", "altitude": "BARO.Alt"})
    )
    assert other.metadata.topic_map == {
        **log.metadata.topic_map,
        "imu": "IMU3",
        "altitude": "BARO.Alt",
    }
    assert not np.array_equal(other["imu"]["acc_x"], log["imu"]["acc_x"])
    with pytest.raises(MissingStreamError, match="IMU7"):
        open_log(path, ImportOptions(progress=False, topics={"imu": "IMU7"}))


def test_new_log_primary_imu_follows_the_ekf(real_logs: Path) -> None:
    path = real_logs / "ardupilot" / "ADGFuzz_sitl_copter_00000001.BIN"
    log = open_log(path, OPTS)
    assert log.metadata.topic_map["imu"] == "IMU[0]"
    assert "EK3_IMU_MASK = 3" in log.metadata.extra["imu_choice"]
    assert log.metadata.topic_map["attitude"] == "XKQ[0]"
    second = open_log(path, ImportOptions(progress=False, topics={"imu": "IMU[1]"}))
    assert second.metadata.topic_map["imu"] == "IMU[1]"
    reasons = [m["reason"] for m in log.metadata.extra["modes"]]
    assert reasons == ["RC_COMMAND", "GCS_COMMAND"]


@pytest.mark.parametrize("name", WITH_IMU)
def test_text_log_gives_the_same_flightlog(tmp_path: Path, real_logs: Path, name: str) -> None:
    src = real_logs / "ardupilot" / name
    bin_to_text(src, tmp_path / "flight.log")
    text, binary = open_log(tmp_path / "flight.log", OPTS), open_log(src, OPTS)
    assert text.metadata.format == "dataflash-text"
    assert set(text.streams) == set(binary.streams)
    for role, df in binary.streams.items():
        np.testing.assert_array_equal(text[role].to_numpy(), df.to_numpy(), err_msg=role)
    assert text.events == binary.events
    assert text.metadata.start_ns == binary.metadata.start_ns


def test_made_throw_log(tmp_path: Path) -> None:
    path = throw_log(tmp_path / "throw.bin")
    log = open_log(path, OPTS)
    ev = [(e.text, e.code) for e in log.events if e.kind == "mode"]
    assert ev == [("STABILIZE", 0), ("THROW", 18), ("LOITER", 5)]
    assert [m["reason"] for m in log.metadata.extra["modes"]] == [
        "RC_COMMAND", "GCS_COMMAND", "THROW_COMPLETE"
    ]  # fmt: skip
    stages = [s["name"] for s in log.metadata.extra["throw_stages"]]
    assert stages == ["Throw_Disarmed", "Throw_Detecting", "Throw_Uprighting", "Throw_PosHold"]
    throw = next(e for e in log.events if e.text == "THROW")
    assert throw.t == pytest.approx(1.0, abs=1e-5)
    imu = log["imu"]
    falling = (imu["t"] > 1.55) & (imu["t"] < 2.05)
    # logged in deg/s (the FMTU says so): 6 rad/s about x, which FRD and FLU share
    np.testing.assert_allclose(imu.loc[falling, "gyro_x"], 6.0, rtol=1e-6)
    np.testing.assert_allclose(imu.loc[~falling & (imu["t"] < 1.4), "acc_z"], 9.80665, rtol=1e-6)
    ctl = log["controller"]
    assert list(ctl.columns) == ["t", "u_1", "u_2", "u_3", "u_4"]
    np.testing.assert_allclose(ctl.loc[ctl["t"] > 1.6, "u_1"], 0.5)  # (1500 - 1100) / 800
    np.testing.assert_allclose(ctl.loc[ctl["t"] < 1.4, "u_1"], 0.0)
    att = log["attitude"]
    rot = Rotation.from_quat(att[["q_w", "q_x", "q_y", "q_z"]].to_numpy(), scalar_first=True)
    t_att = att["t"].to_numpy()
    before, mid = np.argmin(np.abs(t_att - 1.4)), np.argmin(np.abs(t_att - 1.75))
    # FLU x = FRD x: 0.25 s at 6 rad/s about body x in FRD is 1.5 rad about body x in FLU
    turn = (rot[before].inv() * rot[mid]).as_rotvec()
    np.testing.assert_allclose(turn, [6.0 * (t_att[mid] - 1.5), 0.0, 0.0], atol=1e-4)
    result = replay_log(log)
    (fall,) = [(a, b) for a, b in result.trace.events.free_falls if b - a > 0.3]
    assert fall[0] == pytest.approx(1.5, abs=0.02) and fall[1] == pytest.approx(2.1, abs=0.02)
    assert result.comparison == {}  # u_i are normalised commands, not the Trace's f_i [N]


def test_motor_commands_survive_the_canonical_csv(tmp_path: Path) -> None:
    """u_i (MOTOR_COMMANDS) are a documented controller column set: written and read back."""
    log = open_log(throw_log(tmp_path / "throw.bin"), OPTS)
    out = write_log(log, tmp_path / "throw.csv")
    back = open_log(out, OPTS)
    assert list(back["controller"].columns) == ["t", "u_1", "u_2", "u_3", "u_4"]
    t = back["controller"]["t"].to_numpy()
    np.testing.assert_allclose(back["controller"].loc[t > 1.6, "u_1"], 0.5)  # (1500 - 1100) / 800
    u_1 = back["controller"]["u_1"].to_numpy()
    assert np.isnan(u_1[0]) and t[0] < log["controller"]["t"].iloc[0]  # none logged yet
    np.testing.assert_allclose(u_1[(t < 1.4)][1:], 0.0)


def test_header_time_source_is_refused(tmp_path: Path) -> None:
    path = throw_log(tmp_path / "throw.bin")
    with pytest.raises(Exception, match="one clock"):
        open_log(path, ImportOptions(progress=False, time_source="header"))


def test_primary_imu_is_the_primary_cores(tmp_path: Path) -> None:
    from tests.flightlog.dataflash_synth import Writer

    w = Writer()
    w.define(129, "PARM", "QNf", "TimeUS,Name,Value")
    w.define(130, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define(131, "XKF4", "QBB", "TimeUS,C,PI")
    w.define(132, "UNIT", "QbZ", "TimeUS,Id,Label")
    w.define(133, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds")
    w.add("UNIT", 0, ord("#"), "instance")
    w.add("FMTU", 0, 130, "-#------", "--------")  # the instance column is what FMTU marks
    w.add("PARM", 0, "AHRS_EKF_TYPE", 3.0)
    w.add("PARM", 0, "EK3_IMU_MASK", 6.0)  # core 0 on IMU 1, core 1 on IMU 2
    for i in range(200):
        for inst in range(3):
            w.add("IMU", 1000 * i, inst, 0.0, 0.0, 0.0, 0.0, 0.0, -9.80665 - inst)
        w.add("XKF4", 1000 * i, 0, 1 if i >= 50 else 0)  # core 1 is primary from sample 50
    log = open_log(w.save(tmp_path / "lanes.bin"), OPTS)
    assert log.metadata.topic_map["imu"] == "IMU[2]"  # core 1 -> 2nd set bit of 0b110
    assert log["imu"]["acc_z"].iloc[0] == pytest.approx(9.80665 + 2, rel=1e-6)
    assert any("changed 1 time(s)" in x for x in log.metadata.warnings)


@pytest.mark.parametrize(("name", "leap_diff"), [(WITH_IMU[0], 1.0), (WITH_IMU[1], 0.0)])
def test_start_time_from_gps_with_the_leap_seconds_of_its_date(
    real_logs: Path, name: str, leap_diff: float
) -> None:
    """pymavlink puts GPS time on UTC with 18 leap seconds always; 2015 had 17.

    pymavlink takes its time base from one GPS record, flightlog the median over the
    3-D fixes: they differ by the GPS records' latency jitter (56 ms on log171).
    """
    path = real_logs / "ardupilot" / name
    log = open_log(path, OPTS)
    base = reference(path, set())["base"]
    boot0 = log.metadata.extra["boot_time_at_t0_s"]
    assert log.metadata.start_ns * 1e-9 - (base + boot0) == pytest.approx(leap_diff, abs=0.1)
