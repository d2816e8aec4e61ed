"""CSV through a TOML column/unit map; the canonical CSV's bad inputs; the ansfl recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from controller.quaternion import euler_zyx_array
from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions, open_log
from flightlog.importers.csv.mapping import STANDARD_GRAVITY
from flightlog.importers.frames import euler_to_quat, rotate_vectors

REPO = Path(__file__).resolve().parents[2]
ANSFL_MAP = REPO / "sample_logs" / "maps" / "ansfl.toml"
M_ENU_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
M_FRD_FLU = np.diag([1.0, -1.0, -1.0])


def _read(csv: Path, mapping: Path) -> object:
    return open_log(csv, ImportOptions(mapping=mapping, progress=False))


@pytest.mark.parametrize("seq", ["ZYX", "XYZ", "zyx", "ZXZ", "yxz"])
def test_euler_matches_scipy(seq: str) -> None:
    ang = np.random.default_rng(3).uniform(-3.0, 3.0, (200, 3))
    ang[:, 1] /= 2.5
    want = Rotation.from_euler(seq, ang).as_quat()[:, [3, 0, 1, 2]]
    got = euler_to_quat(ang, seq)
    assert np.allclose(np.abs(np.sum(want * got, axis=1)), 1.0, atol=1e-12)


def _px4_style(tmp: Path) -> tuple[Path, Path, dict[str, np.ndarray]]:
    """IMU in g and deg/s, FRD, with a flipped, negated axis; NED xyzw attitude; 10 Hz baro."""
    rng = np.random.default_rng(7)
    n = 400
    t_ms = 1000.0 + np.arange(n) * 5.0  # 200 Hz in ms, starting at 1 s
    r_ned_frd = Rotation.from_euler(
        "ZYX",
        np.column_stack(
            [np.linspace(0, 2, n), 0.3 * np.sin(np.arange(n) / 40), 0.2 * np.cos(np.arange(n) / 30)]
        ),
    )
    f_frd = r_ned_frd.inv().apply([0.0, 0.0, -STANDARD_GRAVITY])  # specific force at rest, FRD
    w_frd = rng.normal(size=(n, 3))
    q = r_ned_frd.as_quat()  # xyzw
    imu = pd.DataFrame(
        {
            "stamp_ms": t_ms,
            "ay_g": -f_frd[:, 1] / STANDARD_GRAVITY,
            "ax_g": f_frd[:, 0] / STANDARD_GRAVITY,
            "az_g": f_frd[:, 2] / STANDARD_GRAVITY,
            "p": np.degrees(w_frd[:, 0]),
            "q": np.degrees(w_frd[:, 1]),
            "r": np.degrees(w_frd[:, 2]),
            " qx": q[:, 0],
            "qy": q[:, 1],
            "qz": q[:, 2],
            "qw": q[:, 3],
        }
    )
    csv = tmp / "imu.csv"
    imu.to_csv(csv, index=False)
    t_b = np.arange(0.9, 3.0, 0.1)  # [s] on the same clock, starts before the IMU
    down = -(5.0 + t_b)  # NED down coordinate: 5.9..7.9 m up
    (tmp / "data").mkdir()
    pd.DataFrame({"time_s": t_b, "Down_cm": down * 100.0}).to_csv(
        tmp / "data" / "baro.csv", index=False
    )
    mapping = tmp / "px4.toml"
    mapping.write_text(
        """
[time]
column = "stamp_ms"
unit = "ms"

[imu]
frame = "FRD"
acc = { columns = ["ax_g", "-ay_g", "az_g"], unit = "g" }
gyro = { columns = ["p", "q", "r"], unit = "deg/s" }

[attitude]
frame = "NED"
quaternion = { columns = ["qx", "qy", "qz", "qw"], order = "xyzw" }

[altitude]
file = "data/baro.csv"
frame = "NED"
time = { column = "time_s", unit = "s" }
z = { column = "Down_cm", unit = "cm" }
"""
    )
    truth = {
        "r_enu_flu": Rotation.from_matrix(M_ENU_NED @ r_ned_frd.as_matrix() @ M_FRD_FLU).as_quat(),
        "f_flu": f_frd @ M_FRD_FLU.T,
        "w_flu": w_frd @ M_FRD_FLU.T,
        "z": -down,
        "t_b": t_b,
    }
    return csv, mapping, truth


def test_mapped_px4_style_csv(tmp_path: Path) -> None:
    csv, mapping, truth = _px4_style(tmp_path)
    log = _read(csv, mapping)
    imu, att, alt = log["imu"], log["attitude"], log["altitude"]
    # one time base: the baro starts 0.1 s before the IMU
    assert alt["t"].iloc[0] == 0.0 and imu["t"].iloc[0] == pytest.approx(0.1)
    assert np.allclose(np.diff(imu["t"]), 0.005)
    assert np.allclose(imu[["acc_x", "acc_y", "acc_z"]], truth["f_flu"], atol=1e-9)
    assert np.allclose(imu[["gyro_x", "gyro_y", "gyro_z"]], truth["w_flu"], atol=1e-9)
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    want = truth["r_enu_flu"][:, [3, 0, 1, 2]]
    assert np.allclose(np.abs(np.sum(q * want, axis=1)), 1.0, atol=1e-9)
    # physical: the specific force turned into the world is +g up
    assert np.allclose(
        rotate_vectors(q, imu[["acc_x", "acc_y", "acc_z"]]), [0, 0, STANDARD_GRAVITY]
    )
    assert np.allclose(alt["z"], truth["z"])
    conv = "\n".join(log.metadata.conversions)
    for text in (
        "g -> m/s^2",
        "deg/s -> rad/s",
        "FRD -> FLU",
        "xyzw -> wxyz",
        "NED <- FRD",
        "'ay_g' negated",
        "[ms] -> s",
        "from baro.csv",
        "altitude.z: -value [cm]",
    ):
        assert text in conv
    assert log.metadata.warnings == []
    assert log.metadata.topic_map["imu"].startswith("imu.csv: ax_g, -ay_g, az_g")


def _simple(tmp: Path, rows: str, map_extra: str = "") -> tuple[Path, Path]:
    csv = tmp / "log.csv"
    csv.write_text("time,ax,ay,az,gx,gy,gz\n" + rows)
    mapping = tmp / "m.toml"
    mapping.write_text(
        '[time]\ncolumn = "time"\n' + map_extra + "\n[imu]\n"
        'acc = { columns = ["ax", "ay", "az"] }\ngyro = { columns = ["gx", "gy", "gz"] }\n'
    )
    return csv, mapping


IMU_TABLE = (
    '[imu]\nacc = { columns = ["ax", "ay", "az"] }\ngyro = { columns = ["gx", "gy", "gz"] }\n'
)
GOOD = "".join(f"{i * 0.01:.2f},0,0,9.81,0,0,0\n" for i in range(6))


def test_nan_rows_are_dropped_with_a_count(tmp_path: Path) -> None:
    rows = GOOD.splitlines()
    rows[2] = "0.02,0,,9.81,0,0,0"
    rows[4] = "0.04,nan,0,9.81,0,0,0"
    csv, mapping = _simple(tmp_path, "\n".join(rows) + "\n")
    log = _read(csv, mapping)
    assert len(log["imu"]) == 4
    assert any(
        "2 row(s) of log.csv with NaN" in w and "data row 3" in w for w in log.metadata.warnings
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda r: [*r[:3], r[2], *r[4:]], "duplicate timestamp at data row 4"),
        (lambda r: [*r[:3], r[1], *r[4:]], "decreasing timestamp at data row 4"),
    ],
)
def test_bad_timestamps_name_the_row(tmp_path: Path, edit: object, message: str) -> None:
    rows = GOOD.splitlines()
    rows[0] = "0.00,0,,9.81,0,0,0"  # a NaN row first: the row number must still be the file's
    csv, mapping = _simple(tmp_path, "\n".join(edit(rows)) + "\n")  # type: ignore[operator]
    with pytest.raises(LogFormatError, match=message):
        _read(csv, mapping)


def test_duplicate_policy(tmp_path: Path) -> None:
    rows = GOOD.splitlines()
    rows[3] = rows[3].replace("0.03,0,", "0.02,1,")
    csv, mapping = _simple(tmp_path, "\n".join(rows) + "\n", 'duplicates = "keep-last"\n')
    log = _read(csv, mapping)
    assert len(log["imu"]) == 5 and log["imu"]["acc_x"].iloc[2] == 1.0
    assert any("1 duplicate timestamp(s)" in w for w in log.metadata.warnings)


@pytest.mark.parametrize(
    ("map_text", "message"),
    [
        (
            IMU_TABLE + "accel_bias = 1\n",
            "unknown key 'imu.accel_bias'",
        ),
        (
            '[imu]\nacc = { columns = ["ax", "ay", "az"], units = "g" }\n',
            "unknown key 'imu.acc.units'",
        ),
        (
            IMU_TABLE.replace('"az"] }', '"az"], unit = "G" }'),
            "unknown unit 'G'",
        ),
        ('[imu]\nacc = { columns = ["ax", "ay", "az"] }\n', "needs gyro"),
        ("[attitude]\n", "no \\[imu\\] table"),
        ("[imu\n", "not a valid TOML map"),
        ('[imu]\nframe = "NWU"\nacc = { columns = ["ax", "ay", "az"] }\n', "unknown frame 'NWU'"),
    ],
)
def test_map_errors_name_the_key(tmp_path: Path, map_text: str, message: str) -> None:
    csv, mapping = _simple(tmp_path, GOOD)
    mapping.write_text('[time]\ncolumn = "time"\n' + map_text)
    with pytest.raises(LogFormatError, match=message) as err:
        _read(csv, mapping)
    assert str(mapping) in str(err.value)


def test_missing_column_and_file_are_named(tmp_path: Path) -> None:
    csv, mapping = _simple(tmp_path, GOOD)
    mapping.write_text(mapping.read_text().replace('"gz"', '"Gyr_Z"'))
    with pytest.raises(LogFormatError, match=r"missing column 'Gyr_Z' for imu.gyro") as err:
        _read(csv, mapping)
    assert str(csv) in str(err.value)
    mapping.write_text(
        mapping.read_text() + '\n[altitude]\nfile = "nope.csv"\nz = { column = "h" }\n'
    )
    mapping.write_text(mapping.read_text().replace('"Gyr_Z"', '"gz"'))
    with pytest.raises(LogFormatError, match=r"nope.csv: file named in the map not found"):
        _read(csv, mapping)


# -- the canonical CSV (flightlog/importers/csv/canonical.py) ------------------------------------

CANON = "t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z\n"


def test_canonical_csv_bad_inputs(tmp_path: Path) -> None:
    p = tmp_path / "c.csv"
    p.write_text("t,acc_x,acc_y,acc_z,gyro_x,gyro_y\n0,0,0,9.8,0,0\n")
    with pytest.raises(LogFormatError, match=r"missing required column.*gyro_z"):
        open_log(p)
    p.write_text(CANON + "0,0,0,9.8,0,0,0\n0.01,0,,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n")
    log = open_log(p)
    assert len(log["imu"]) == 2 and any("1 row(s) with NaN" in w for w in log.metadata.warnings)
    # a NaN row before the bad one: the row named is still the file's 4th data row
    for rows, kind in (("0.01", "duplicate"), ("0.005", "decreasing")):
        p.write_text(
            CANON
            + f"0,0,0,9.8,0,0,0\n0.01,0,,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n{rows},0,0,9.8,0,0,0\n"
        )
        with pytest.raises(LogFormatError, match=f"{kind} timestamp in column 't' at data row 4"):
            open_log(p)
    p.write_text(CANON)
    with pytest.raises(LogFormatError, match=r"no data rows"):
        open_log(p)


# -- the real ansfl recordings ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "n_imu", "n_gt", "z_range", "gyro_max"),
    [
        ("ansfl_vertical_path_1", 3901, 326, (7.7, 29.7), 2.28),
        ("ansfl_vertical_path_7", 2796, 234, (1.0, 4.1), 2.46),
    ],
)
def test_ansfl_through_the_shipped_map(
    real_logs: Path,
    path: str,
    n_imu: int,
    n_gt: int,
    z_range: tuple[float, float],
    gyro_max: float,
) -> None:
    folder = real_logs / path
    log = _read(folder / "IMU_1.csv", ANSFL_MAP)
    imu, att, alt = log["imu"], log["attitude"], log["altitude"]
    assert (len(imu), len(att), len(alt)) == (n_imu, n_imu, n_gt)
    assert 1.0 / np.median(np.diff(imu["t"])) == pytest.approx(120.0, rel=1e-3)
    assert 1.0 / np.median(np.diff(alt["t"])) == pytest.approx(10.0, rel=1e-3)
    assert alt["t"].iloc[-1] == pytest.approx(imu["t"].iloc[-1], abs=0.05)  # one time axis
    assert (alt["z"].min(), alt["z"].max()) == pytest.approx(z_range, abs=0.05)
    gyro = np.linalg.norm(imu[["gyro_x", "gyro_y", "gyro_z"]], axis=1)
    assert gyro.max() == pytest.approx(gyro_max, abs=0.01)  # deg/s -> rad/s
    # gravity: the 1 s-averaged specific force, turned into ENU by the Euler attitude, is +g up
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    world = rotate_vectors(q, imu[["acc_x", "acc_y", "acc_z"]].to_numpy())
    assert world.mean(axis=0) == pytest.approx([0.0, 0.0, 9.78], abs=0.25)
    assert np.median(imu["acc_z"]) > 8.0  # roughly level: body z up
    # the Xsens attitude agrees with the DJI's own (GT.csv, NED/FRD, degrees)
    gt = pd.read_csv(folder / "GT.csv")
    gt.columns = [c.strip() for c in gt.columns]
    i = np.clip(np.searchsorted(att["t"].to_numpy(), gt["time"].to_numpy()), 0, len(att) - 1)
    roll, pitch, yaw = np.degrees(euler_zyx_array(q[i])).T
    assert np.median(np.abs(roll - gt["roll(degrees)"])) < 3.0
    assert np.median(np.abs(pitch + gt["pitch(degrees)"])) < 2.0  # FLU pitch = -FRD pitch
    heading = (90.0 - gt["compass_heading(degrees)"] - yaw + 180.0) % 360.0 - 180.0
    assert abs(np.median(heading)) < 20.0  # ENU yaw = 90 deg - compass heading
    conv = "\n".join(log.metadata.conversions)
    assert "deg/s -> rad/s" in conv and "Euler ZYX" in conv and "from GT.csv" in conv
    assert log.metadata.extra["gravity_self_test"]["warnings"] == []


def test_ansfl_path_7_duplicate_stamp(real_logs: Path, tmp_path: Path) -> None:
    folder = real_logs / "ansfl_vertical_path_7"
    log = _read(folder / "IMU_1.csv", ANSFL_MAP)
    assert any(
        "duplicate timestamp(s)" in w and "data row 2476" in w for w in log.metadata.warnings
    )
    strict = tmp_path / "strict.toml"
    strict.write_text(ANSFL_MAP.read_text().replace('duplicates = "keep-first"', ""))
    with pytest.raises(LogFormatError, match=r"duplicate timestamp at data row 2476"):
        _read(folder / "IMU_1.csv", strict)


def test_epoch_times_in_two_units_with_an_offset(tmp_path: Path) -> None:
    t0_ns = 1_700_000_000_123_456_789
    n = 50
    imu = pd.DataFrame({"stamp": t0_ns + np.arange(n) * 10_000_000})  # 100 Hz, ns since epoch
    for c in ("ax", "ay", "gx", "gy", "gz"):
        imu[c] = 0.0
    imu["az"] = 9.81
    imu.to_csv(tmp_path / "imu.csv", index=False)
    # the range sensor's clock runs 0.25 s late: its stamps (us) need -0.25 s
    rng = pd.DataFrame({"us": (t0_ns // 1000 + 250_000) + np.arange(5) * 100_000, "h": 1.5})
    rng.to_csv(tmp_path / "range.csv", index=False)
    mapping = tmp_path / "m.toml"
    mapping.write_text(
        '[time]\ncolumn = "stamp"\nunit = "ns"\nabsolute = true\n'
        + IMU_TABLE
        + '\n[altitude]\nfile = "range.csv"\nz = { column = "h" }\n'
        + 'time = { column = "us", unit = "us", offset = -0.25 }\n'
    )
    log = _read(tmp_path / "imu.csv", mapping)
    # the corrected range stamps start 789 ns before the IMU (us truncate the ns): t = 0 there
    assert log.metadata.start_ns == t0_ns - 789  # every digit kept
    assert log.metadata.extra["time_base"] == "Unix epoch"
    assert np.allclose(log["imu"]["t"], 789e-9 + np.arange(n) * 0.01, atol=1e-12)
    assert np.allclose(log["altitude"]["t"], np.arange(5) * 0.1, atol=1e-12)
    assert any("[us] -> s, offset -0.25 s" in c for c in log.metadata.conversions)


def test_text_in_a_mapped_column(tmp_path: Path) -> None:
    csv, mapping = _simple(tmp_path, GOOD.replace("0.03,0,0,9.81", "0.03,0,oops,9.81"))
    with pytest.raises(LogFormatError, match=r"column 'ay': non-numeric value at data row 4"):
        _read(csv, mapping)


def test_log_dir_works_with_a_relative_csv_path(
    real_logs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``{log_dir}`` is the CSV's folder even when the CSV is named relative to the cwd."""
    work = tmp_path / "cwd"
    (work / "data").mkdir(parents=True)
    for name in ("IMU_1.csv", "GT.csv"):
        (work / "data" / name).write_bytes(
            (real_logs / "ansfl_vertical_path_7" / name).read_bytes()
        )
    monkeypatch.chdir(work)
    log = _read(Path("data/IMU_1.csv"), ANSFL_MAP)
    assert len(log["altitude"]) == 234
