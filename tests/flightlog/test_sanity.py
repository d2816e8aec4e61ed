"""Gravity self-test on synthetic logs with each kind of frame/unit mistake."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from flightlog.importers import ImportOptions, open_log
from flightlog.importers.sanity import gravity_self_test, still_mask
from flightlog.log.types import FlightLog

G = 9.81
RATE = 100.0


def _log(
    acc: np.ndarray, gyro: np.ndarray, q: np.ndarray | None = None, seed: int = 0
) -> FlightLog:
    n = len(acc)
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE
    imu = pd.DataFrame({"t": t})
    for k, a in enumerate("xyz"):
        imu[f"acc_{a}"] = acc[:, k] + rng.normal(0, 0.02 * np.abs(acc).max() / G, n)
    for k, a in enumerate("xyz"):
        imu[f"gyro_{a}"] = gyro[:, k] + rng.normal(0, 0.002, n)
    streams = {"imu": imu}
    if q is not None:
        streams["attitude"] = pd.DataFrame(
            {"t": t, **{f"q_{a}": q[:, k] for k, a in enumerate("wxyz")}}
        )
    return FlightLog(streams=streams)


def _rest(rot: Rotation, seconds: float = 2.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A vehicle at rest with attitude ``rot``: specific force, zero rates, wxyz attitude."""
    n = int(seconds * RATE)
    acc = np.tile(rot.inv().apply([0.0, 0.0, G]), (n, 1))
    q = np.tile(rot.as_quat()[[3, 0, 1, 2]], (n, 1))
    return acc, np.zeros((n, 3)), q


def _turning(seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Turned slowly by hand about a tilted axis at 1 rad/s (gravity only), with its attitude."""
    n = int(seconds * RATE)
    w = np.tile([0.6, 0.3, 0.74], (n, 1))
    rots = Rotation.concatenate(
        [Rotation.identity()] + [Rotation.from_rotvec(w[0] * i / RATE) for i in range(1, n)]
    )
    return rots.inv().apply([0.0, 0.0, G]), w, rots.as_quat()[:, [3, 0, 1, 2]]


def _warnings(log: FlightLog) -> str:
    return "\n".join(gravity_self_test(log).warnings)


def test_right_frames_and_units_give_no_warning() -> None:
    acc, gyro, q = _rest(Rotation.from_euler("xyz", [5, -8, 40], degrees=True))
    res = gravity_self_test(_log(acc, gyro, q))
    assert res.warnings == []
    assert res.still_seconds == pytest.approx(2.0)
    assert res.world_z == pytest.approx(G, abs=0.02)
    assert res.tilt_disagreement_deg is not None and res.tilt_disagreement_deg < 1.0
    assert _warnings(_log(acc, gyro)) == ""


def test_ned_frd_accelerometer_without_attitude() -> None:
    acc, gyro, _ = _rest(Rotation.identity())
    text = _warnings(_log(acc * [1, -1, -1], gyro))
    assert 'acc_z ≈ -9.8 on still segments: this looks like NED/FRD; use frame = "NED"' in text


def test_ned_frd_accelerometer_with_attitude() -> None:
    acc, gyro, q = _rest(Rotation.from_euler("z", 70, degrees=True))
    text = _warnings(_log(acc * [1, -1, -1], gyro, q))
    assert "world z ≈ -9.8" in text and 'use frame = "NED" in the map' in text


def test_upside_down_is_not_a_frame_error() -> None:
    acc, gyro, q = _rest(Rotation.from_euler("x", 180, degrees=True))
    assert acc[0, 2] == pytest.approx(-G)
    assert _warnings(_log(acc, gyro, q)) == ""
    # without attitude: upright then inverted is a vehicle turned over, not NED
    a2, g2, _ = _rest(Rotation.identity())
    assert _warnings(_log(np.vstack([a2, acc]), np.vstack([g2, gyro]))) == ""


def test_g_units() -> None:
    acc, gyro, _ = _rest(Rotation.from_euler("y", 10, degrees=True))
    res = gravity_self_test(_log(acc / G, gyro))
    assert res.acc_norm == pytest.approx(1.0, abs=0.01)
    assert 'set acc unit = "g"' in "\n".join(res.warnings)
    assert 'unit = "mg"' in _warnings(_log(acc / G * 1000.0, gyro))


def test_deg_per_s_gyro_against_the_attitude() -> None:
    acc, gyro, q = _turning()
    assert _warnings(_log(acc, gyro, q)) == ""
    res = gravity_self_test(_log(acc, np.degrees(gyro), q))
    assert res.gyro_to_attitude_rate == pytest.approx(57.3, rel=0.02)
    text = "\n".join(res.warnings)
    assert "the gyro looks like deg/s (confidence medium: the gyro turns 57.3 x" in text
    assert 'set gyro unit = "deg/s" in the map' in text


def test_deg_per_s_gyro_without_attitude() -> None:
    acc, gyro, _ = _turning()
    gyro = gyro * 2.0  # 2.1 rad/s = 120 deg/s: a quiet log in deg/s goes unnoticed, this not
    assert _warnings(_log(acc, gyro)) == ""
    assert 'set gyro unit = "deg/s"' in _warnings(_log(acc, np.degrees(gyro)))


def test_quaternion_order_mistake() -> None:
    acc, gyro, q = _rest(Rotation.from_euler("ZYX", [30, 35, -20], degrees=True))
    text = _warnings(_log(acc, gyro, q[:, [1, 2, 3, 0]]))  # xyzw read as wxyz
    assert "attitude and accelerometer disagree" in text and "xyzw/wxyz" in text


def test_still_mask_needs_half_a_second_of_quiet() -> None:
    acc, gyro, _ = _rest(Rotation.identity(), 3.0)
    acc[120:140] += [3.0, 0.0, 0.0]  # a knock inside the third window
    mask = still_mask(_log(acc, gyro)["imu"])
    assert mask[:100].all() and not mask[100:150].any() and mask[150:].all()


def test_open_log_runs_the_self_test(tmp_path: Path) -> None:
    acc, gyro, _ = _rest(Rotation.identity())
    csv = tmp_path / "g.csv"
    _log(acc / G, gyro)["imu"].to_csv(csv, index=False)
    log = open_log(csv, ImportOptions(progress=False))
    assert any(w.startswith("gravity self-test: |a| ≈ 1.00") for w in log.metadata.warnings)
    assert log.metadata.extra["gravity_self_test"]["acc_norm"] == pytest.approx(1.0, abs=0.01)
    # the fix it names works: the same file through a map with unit = "g"
    mapping = tmp_path / "m.toml"
    mapping.write_text(
        '[imu]\nacc = { columns = ["acc_x", "acc_y", "acc_z"], unit = "g" }\n'
        'gyro = { columns = ["gyro_x", "gyro_y", "gyro_z"] }\n'
    )
    fixed = open_log(csv, ImportOptions(mapping=mapping, progress=False))
    assert not any("gravity self-test" in w for w in fixed.metadata.warnings)


def test_real_ardrone_bag_passes(real_logs: Path) -> None:
    log = open_log(real_logs / "ardrone_imu.bag", ImportOptions(progress=False))
    res = log.metadata.extra["gravity_self_test"]
    assert res["warnings"] == []
    assert res["still_seconds"] > 20.0  # it lies still for long stretches, upright and inverted
    assert res["gyro_to_attitude_rate"] == pytest.approx(1.0, abs=0.1)


# ---- real logs: no false alarm, and the mistakes made from them are still caught --------------


def _real(real_logs: Path, name: str) -> FlightLog:
    if name.startswith("ansfl"):
        csv = real_logs / name / "IMU_1.csv"
        mapping = Path(__file__).resolve().parents[2] / "sample_logs" / "maps" / "ansfl.toml"
        return open_log(csv, ImportOptions(progress=False, mapping=mapping))
    return open_log(real_logs / name, ImportOptions(progress=False))


REAL = [
    "ardrone_imu.bag",
    "test.ulg",
    "sample.ulg",
    "ansfl_vertical_path_1",
    "ansfl_vertical_path_7",
]


@pytest.mark.parametrize("name", REAL)
def test_real_logs_give_no_unit_warning(real_logs: Path, name: str) -> None:
    log = _real(real_logs, name)
    check = log.metadata.extra["gravity_self_test"]
    assert check["warnings"] == [], check["warnings"]
    assert check["gyro_unit"]["verdict"] in ("rad/s", "unknown")
    if "attitude" in log:  # every one of them has its own sensor's attitude
        assert check["gyro_unit"]["votes"]["attitude"] == "rad/s"


def _scaled(
    log: FlightLog, gyro: float = 1.0, acc: float = 1.0, attitude: bool = True
) -> FlightLog:
    imu = log["imu"].copy()
    imu[["gyro_x", "gyro_y", "gyro_z"]] *= gyro
    imu[["acc_x", "acc_y", "acc_z"]] *= acc
    streams = {"imu": imu}
    if attitude and "attitude" in log:
        streams["attitude"] = log["attitude"]
    return FlightLog(streams=streams, metadata=log.metadata)


@pytest.mark.parametrize("name", ["ardrone_imu.bag", "test.ulg", "sample.ulg"])
def test_a_deg_per_s_gyro_made_from_a_real_log_is_caught(real_logs: Path, name: str) -> None:
    log = _real(real_logs, name)
    res = gravity_self_test(_scaled(log, gyro=np.degrees(1.0)))
    assert res.gyro_unit["verdict"] == "deg/s"
    assert res.gyro_unit["votes"]["attitude"] == "deg/s"
    assert res.gyro_unit["confidence"] in ("medium", "high")
    assert any("the gyro looks like deg/s (confidence" in w for w in res.warnings)
    # without an attitude the still segments (or, at least, the range) still say so
    bare = gravity_self_test(_scaled(log, gyro=np.degrees(1.0), attitude=False))
    assert bare.gyro_unit["verdict"] == "deg/s"
    assert any('set gyro unit = "deg/s"' in w for w in bare.warnings)


def test_the_ardrone_still_segments_alone_tell_the_gyro_unit(real_logs: Path) -> None:
    log = _real(real_logs, "ardrone_imu.bag")
    good = gravity_self_test(_scaled(log, attitude=False)).gyro_unit
    bad = gravity_self_test(_scaled(log, gyro=np.degrees(1.0), attitude=False)).gyro_unit
    assert good["votes"] == {"still segments": "rad/s"} and good["verdict"] == "rad/s"
    assert bad["votes"] == {"still segments": "deg/s"} and bad["confidence"] == "medium"


@pytest.mark.parametrize("name", ["ardrone_imu.bag", "test.ulg", "sample.ulg"])
def test_a_g_unit_accelerometer_made_from_a_real_log_is_caught(real_logs: Path, name: str) -> None:
    res = gravity_self_test(_scaled(_real(real_logs, name), acc=1.0 / 9.80665))
    text = "\n".join(res.warnings)
    assert "the accelerometer looks like it is in g (confidence high" in text
    assert "gyro" not in text


def test_a_vibrating_rad_per_s_gyro_is_not_called_deg_per_s(real_logs: Path) -> None:
    """imu_tools' sparkfun_razor.bag: a rad/s gyro whose vibration peaks reach 41."""
    log = _real(real_logs, "ardrone_imu.bag")
    shaken = _scaled(log, attitude=False)
    imu = shaken["imu"]
    t = imu["t"].to_numpy()
    buzz = (t > 60.0) & (t < 60.3)
    rng = np.random.default_rng(4)
    imu.loc[buzz, ["gyro_x", "gyro_y"]] += rng.normal(0, 18.0, (int(buzz.sum()), 2))
    assert np.linalg.norm(imu[["gyro_x", "gyro_y", "gyro_z"]], axis=1).max() > 40
    res = gravity_self_test(shaken)
    assert not any("gyro" in w for w in res.warnings), res.warnings


def test_windows_a_column_at_a_time_equal_the_n_by_3_reduction() -> None:
    """Issue 27: the still windows' means and spreads, reduced a column at a time, are the
    bits of the (N, 3) reduction they replace, on C and F layouts, with inf samples."""
    from flightlog.importers.sanity import ACC_STEADY, _sorted_windows

    rng = np.random.default_rng(11)
    n = 5000
    acc = rng.normal(0.0, 0.05, (n, 3)) + np.array([0.1, -0.2, 9.81])
    acc[rng.integers(0, n, 40)] *= rng.uniform(0.5, 3.0, (40, 1))  # some shaken samples
    acc[123, 1] = np.inf
    bins = np.sort(rng.integers(0, 300, n))
    bins[-1] = 400  # a window of one sample
    gyro = np.abs(rng.normal(size=n))
    starts = np.flatnonzero(np.r_[True, bins[1:] != bins[:-1]])
    count = np.diff(np.r_[starts, n])
    for layout in (np.ascontiguousarray(acc), np.asfortranarray(acc)):
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.add.reduceat(layout, starts, axis=0) / count[:, None]
            dev = layout - np.repeat(mean, count, axis=0)
            std = np.sqrt(np.add.reduceat(dev * dev, starts, axis=0) / (count - 1)[:, None])
        std[count < 2] = np.nan
        norm = np.sqrt(mean[:, 0] ** 2 + mean[:, 1] ** 2 + mean[:, 2] ** 2)
        spread = np.fmax(np.fmax(std[:, 0], std[:, 1]), std[:, 2])
        want = (count >= 5) & (spread < ACC_STEADY * norm)
        got = _sorted_windows(bins, [layout[:, j] for j in range(3)], gyro)
        np.testing.assert_array_equal(got.steady.to_numpy(), want)
        np.testing.assert_array_equal(got.gyro_max.to_numpy(), np.fmax.reduceat(gyro, starts))
        assert 0 < want.sum() < len(want)  # both kinds of window


def test_orientations_at_some_samples_are_those_of_every_sample() -> None:
    """Issue 27: the gyro-unit check integrates the turn once and keeps only the samples it
    asks for; those rows are the bits of the whole integration, repeats and sample 0 too."""
    from flightlog.importers.gyro_unit import _kernel_column, _orientations_at

    rng = np.random.default_rng(12)
    n = 400
    t = np.cumsum(rng.uniform(0.001, 0.02, n))
    t[50] = t[49]  # a repeated time: no turn
    g = [_kernel_column(rng.normal(0.0, 2.0, n)) for _ in range(3)]
    assert not any(c.flags.writeable for c in g)
    tt = _kernel_column(t)
    every = _orientations_at(tt, g[0], g[1], g[2], 1.0, np.arange(n, dtype=np.int64))
    assert every.shape == (n, 4)
    np.testing.assert_array_equal(every[0], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(every, axis=1), 1.0, atol=1e-12)
    # against scipy: the same increments composed as rotation vectors
    from scipy.spatial.transform import Rotation

    w = np.column_stack(g)
    inc = 0.5 * (w[1:] + w[:-1]) * np.diff(t)[:, None]
    r = Rotation.identity()
    for k in range(1, n):
        r = r * Rotation.from_rotvec(inc[k - 1])
    assert Rotation.from_quat(every[-1], scalar_first=True).approx_equal(r, atol=1e-9)
    at = np.array([0, 0, 3, 50, 50, 51, 399], dtype=np.int64)
    some = _orientations_at(tt, g[0], g[1], g[2], 1.0, at)
    np.testing.assert_array_equal(some, every[at], strict=True)
    assert _orientations_at(tt, g[0], g[1], g[2], 1.0, np.zeros(0, np.int64)).shape == (0, 4)


def test_column_means_are_the_column_major_means() -> None:
    """The gyro-unit check's segment means, a column at a time, are the bits of
    ``mean(axis=0)`` of a column-major (N, 3) array's rows, whatever the columns' strides."""
    from flightlog.importers.gyro_unit import column_means

    rng = np.random.default_rng(13)
    a = rng.normal(9.81, 3.0, (2000, 3)) * 10.0 ** rng.integers(-3, 3, (1, 3))
    f = np.asfortranarray(a)
    strided = [a[:, j] for j in range(3)]  # views of a row-major array
    for lo, hi in ((0, 10), (5, 12), (100, 1100), (1990, 2000), (7, 8)):
        want = f[lo:hi].mean(axis=0)
        np.testing.assert_array_equal(column_means(strided, lo, hi), want, strict=True)
        np.testing.assert_array_equal(column_means([f[:, j] for j in range(3)], lo, hi), want)
