"""PlotJuggler-style wide CSVs (issue 13, item 10), written here the way PlotJuggler's CSV
export writes them (its ParserROS field names: ``/imu/orientation_covariance/[0;0]``,
``/imu/header/stamp/sec``; times with 6 decimals, values with 12 significant digits,
empty cells where a topic has no sample) from the real AR.Drone bag."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from flightlog.importers import ImportOptions, detect_format, open_log

OPTS = ImportOptions(progress=False)


def _cov(prefix: str, c: Any, n: int = 3) -> dict[str, float]:
    return {f"{prefix}/[{i};{j}]": float(c[i * n + j]) for i in range(n) for j in range(i, n)}


def _fields(topic: str, m: Any) -> dict[str, Any]:
    """One message flattened as PlotJuggler's ROS parser names its fields."""
    h = m.header
    out: dict[str, Any] = {
        f"{topic}/header/seq": h.seq,
        f"{topic}/header/stamp/sec": h.stamp.sec,
        f"{topic}/header/stamp/nanosec": h.stamp.nanosec,
    }
    if hasattr(m, "linear_acceleration"):
        q, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
        out.update({f"{topic}/orientation/{k}": getattr(q, k) for k in "xyzw"})
        out.update(_cov(f"{topic}/orientation_covariance", m.orientation_covariance))
        out.update({f"{topic}/angular_velocity/{k}": getattr(w, k) for k in "xyz"})
        out.update({f"{topic}/linear_acceleration/{k}": getattr(a, k) for k in "xyz"})
    else:
        f = m.magnetic_field
        out.update({f"{topic}/magnetic_field/{k}": getattr(f, k) for k in "xyz"})
    return out


def write_plotjuggler_csv(bag: Path, out: Path, time_column: str = "__time") -> list[int]:
    """The bag as PlotJuggler exports it; returns the receive times [ns] of /ardrone/imu."""
    rows: dict[int, dict[str, Any]] = {}
    imu_t = []
    with AnyReader([bag]) as r:
        for c, t, raw in r.messages():
            t_us = round(t / 1000)  # PlotJuggler writes 6 decimals
            rows.setdefault(t_us, {}).update(_fields(c.topic, r.deserialize(raw, c.msgtype)))
            if c.topic == "/ardrone/imu":
                imu_t.append(t_us * 1000)
    names = sorted({k for row in rows.values() for k in row})
    with out.open("w") as fh:
        fh.write(",".join([time_column, *names]) + "\n")
        for t_us in sorted(rows):
            row = rows[t_us]
            cells = ["" if k not in row else format(row[k], ".12g") for k in names]
            fh.write(f"{t_us // 10**6}.{t_us % 10**6:06d}," + ",".join(cells) + "\n")
    return imu_t


@pytest.fixture(scope="module")
def pj_csv(real_logs: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[int]]:
    out = tmp_path_factory.mktemp("pj") / "ardrone_plotjuggler.csv"
    return out, write_plotjuggler_csv(real_logs / "ardrone_imu.bag", out)


def test_a_plotjuggler_csv_reads_like_the_bag(
    real_logs: Path, pj_csv: tuple[Path, list[int]]
) -> None:
    path, imu_t = pj_csv
    assert detect_format(path) == "csv"
    log = open_log(path, OPTS)
    bag = open_log(real_logs / "ardrone_imu.bag", OPTS)
    assert log.metadata.topic_map["imu"] == "/ardrone/imu (sensor_msgs/Imu)"
    assert log.metadata.topic_map["attitude"] == "/ardrone/imu orientation (sensor_msgs/Imu)"
    assert len(log["imu"]) == len(bag["imu"]) == 4308
    for role, cols in (("imu", ["acc_x", "gyro_y", "acc_z"]), ("attitude", ["q_w", "q_z"])):
        np.testing.assert_allclose(log[role][cols], bag[role][cols], rtol=1e-11, atol=1e-15)
    # times from the text, exactly: microsecond stamps on a 2012 epoch, no float rounding
    t = log["imu"]["t"].to_numpy()
    np.testing.assert_array_equal(t, (np.array(imu_t) - imu_t[0]) * 1e-9)
    assert log.metadata.start_ns == imu_t[0]
    assert log.metadata.extra["topics"]["/ardrone/imu"]["messages"] == 4308
    assert log.metadata.extra["gravity_self_test"]["warnings"] == []
    # header stamps are there too
    hdr = open_log(path, ImportOptions(progress=False, time_source="header"))
    np.testing.assert_allclose(hdr["imu"]["t"], open_log(
        real_logs / "ardrone_imu.bag", ImportOptions(progress=False, time_source="header")
    )["imu"]["t"], atol=1e-9)  # fmt: skip


def test_the_current_time_header_and_relative_times(tmp_path: Path) -> None:
    """Newer PlotJuggler writes ``time``; a CSV of relative times has no absolute start."""
    n = 400
    t = np.arange(n) * 0.005
    rng = np.random.default_rng(3)
    acc = rng.normal(0, 0.02, (n, 3)) + np.array([0, 0, 9.81])
    lines = ["time,/mavros/imu/data/angular_velocity/x,/mavros/imu/data/angular_velocity/y,"
             "/mavros/imu/data/angular_velocity/z,/mavros/imu/data/linear_acceleration/x,"
             "/mavros/imu/data/linear_acceleration/y,/mavros/imu/data/linear_acceleration/z,"
             "/rangefinder/range,/rangefinder/min_range,/rangefinder/max_range"]  # fmt: skip
    for i in range(n):
        r = f",{0.5 + 0.001 * i:.12g},0.2,6" if i % 8 == 0 else ",,,"
        lines.append(f"{t[i]:.6f},0,0,0,{acc[i, 0]:.12g},{acc[i, 1]:.12g},{acc[i, 2]:.12g}{r}")
    path = tmp_path / "pj.csv"
    path.write_text("\n".join(lines) + "\n")
    log = open_log(path, OPTS)
    assert log.metadata.start_ns == 0
    assert log.metadata.topic_map["imu"].startswith("/mavros/imu/data ")
    assert log.metadata.topic_map["altitude"] == "/rangefinder (sensor_msgs/Range)"
    assert len(log["altitude"]) == 50
    np.testing.assert_allclose(log["altitude"]["z"], 0.5 + 0.008 * np.arange(50), atol=1e-12)
    assert "attitude" not in log  # no orientation columns: no attitude stream
    np.testing.assert_array_equal(log["imu"]["t"], (np.arange(n) * 5_000_000) * 1e-9)
