"""Time precision on a 2026 epoch (issue 13, item 4): every importer subtracts the start in
integer nanoseconds before turning stamps into float seconds.

At 1.77e18 ns a float64 second count steps by 0.24 us, so ``float(ns) * 1e-9 - t0``
would be off by up to a few hundred nanoseconds; the stamps below are spaced by known,
irregular integer steps and ``t`` must equal ``(ns - ns0) * 1e-9`` exactly.  (ULog on an
epoch boot clock is tested in test_ulog_real_world.py.)"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flightlog.importers import ImportOptions, open_log
from flightlog.log.types import FlightLog
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter, Ros2BagWriter

EPOCH_2026_NS = 1_772_323_200_123_456_789
N = 500


def _steps() -> np.ndarray:
    """Irregular integer steps [ns] between samples (about 5 ms, odd nanoseconds)."""
    rng = np.random.default_rng(11)
    return rng.integers(4_000_001, 6_000_001, N - 1)


def _log(ns: np.ndarray) -> FlightLog:
    rel = (ns - ns[0]) * 1e-9
    rng = np.random.default_rng(2)
    acc = rng.normal(0, 0.05, (N, 3)) + np.array([0, 0, 9.81])
    imu = pd.DataFrame({"t": rel})
    for k, a in enumerate("xyz"):
        imu[f"acc_{a}"] = acc[:, k]
    for a in "xyz":
        imu[f"gyro_{a}"] = rng.normal(0, 0.01, N)
    log = FlightLog(streams={"imu": imu})
    log.metadata.start_ns = int(ns[0])
    return log


def test_float_seconds_would_lose_the_nanoseconds() -> None:
    ns = EPOCH_2026_NS + np.concatenate([[0], np.cumsum(_steps())])
    naive = ns.astype(np.float64) * 1e-9 - float(ns[0]) * 1e-9
    assert np.abs(naive - (ns - ns[0]) * 1e-9).max() > 5e-8  # what the test guards against


@pytest.mark.parametrize(
    ("writer", "name"),
    [
        (McapWriter(), "x.mcap"),
        (Ros1BagWriter(), "x.bag"),
        (Ros2BagWriter(), "x2"),
        (Ros2BagWriter("mcap"), "x3"),
    ],
)
@pytest.mark.parametrize("time_source", ["log", "header"])
def test_ros_formats_keep_every_nanosecond(
    tmp_path: Path, writer: object, name: str, time_source: str
) -> None:
    ns = EPOCH_2026_NS + np.concatenate([[0], np.cumsum(_steps())])
    log = _log(ns)
    # the writers stamp start_ns + round(t * 1e9): exact here, t being (ns - ns0) * 1e-9
    assert np.array_equal(int(ns[0]) + np.round(log["imu"]["t"] * 1e9).astype(np.int64), ns)
    path = writer.write(log, tmp_path / name)  # type: ignore[attr-defined]
    back = open_log(path, ImportOptions(progress=False, time_source=time_source))
    assert back.metadata.start_ns == ns[0]
    np.testing.assert_array_equal(back["imu"]["t"].to_numpy(), (ns - ns[0]) * 1e-9)


def test_plotjuggler_csv_times_are_parsed_digit_by_digit(tmp_path: Path) -> None:
    ns = EPOCH_2026_NS + np.concatenate([[0], np.cumsum(_steps())])
    log = _log(ns)
    lines = ["__time,/imu/linear_acceleration/x,/imu/linear_acceleration/y,"
             "/imu/linear_acceleration/z,/imu/angular_velocity/x,/imu/angular_velocity/y,"
             "/imu/angular_velocity/z"]  # fmt: skip
    vals = log["imu"].to_numpy()[:, 1:]
    for i in range(N):
        s, frac = divmod(int(ns[i]), 10**9)
        lines.append(f"{s}.{frac:09d}," + ",".join(f"{v:.17g}" for v in vals[i]))
    path = tmp_path / "pj.csv"
    path.write_text("\n".join(lines) + "\n")
    back = open_log(path, ImportOptions(progress=False))
    assert back.metadata.start_ns == ns[0]
    np.testing.assert_array_equal(back["imu"]["t"].to_numpy(), (ns - ns[0]) * 1e-9)


def test_mapped_csv_with_integer_nanoseconds(tmp_path: Path) -> None:
    ns = EPOCH_2026_NS + np.concatenate([[0], np.cumsum(_steps())])
    df = _log(ns)["imu"].drop(columns="t")
    df.insert(0, "stamp", ns)
    path = tmp_path / "ns.csv"
    df.to_csv(path, index=False, float_format="%.17g")
    mapping = tmp_path / "m.toml"
    mapping.write_text(
        '[time]\ncolumn = "stamp"\nunit = "ns"\nabsolute = true\n'
        '[imu]\nacc = { columns = ["acc_x", "acc_y", "acc_z"] }\n'
        'gyro = { columns = ["gyro_x", "gyro_y", "gyro_z"] }\n'
    )
    back = open_log(path, ImportOptions(progress=False, mapping=mapping))
    assert back.metadata.start_ns == ns[0]
    np.testing.assert_array_equal(back["imu"]["t"].to_numpy(), (ns - ns[0]) * 1e-9)
