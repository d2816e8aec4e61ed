"""Issue 13's "done when": every real log imports with the counts its own library reads
(rosbags for the bag, pyulog for the ULogs, pandas for the CSVs; the ArduPilot logs are
tested with their importers)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest
from pyulog import ULog
from rosbags.highlevel import AnyReader

from flightlog.importers import ImportOptions, open_log

OPTS = ImportOptions(progress=False)
MAP = Path(__file__).resolve().parents[2] / "sample_logs" / "maps" / "ansfl.toml"


def test_ardrone_bag_counts_equal_rosbags(real_logs: Path) -> None:
    path = real_logs / "ardrone_imu.bag"
    log = open_log(path, OPTS)
    with AnyReader([path]) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        read = {c.topic: sum(1 for _ in r.messages([c])) for c in r.connections}
    assert counts == read == {"/ardrone/imu": 4308, "/ardrone/mag": 4308}
    assert len(log["imu"]) == len(log["attitude"]) == counts["/ardrone/imu"]
    table = log.metadata.extra["topics"]
    assert {t: row["messages"] for t, row in table.items()} == counts


@pytest.mark.parametrize(
    ("name", "roles"),
    [
        (
            "test.ulg",
            {"imu": "sensor_combined", "attitude": "vehicle_attitude",
             "altitude": "vehicle_local_position", "pilot": "manual_control_setpoint"},
        ),
        (
            "sample.ulg",
            {"imu": "sensor_combined", "attitude": "vehicle_attitude",
             "altitude": "vehicle_local_position"},
        ),
    ],
)  # fmt: skip
def test_ulog_counts_equal_pyulog(real_logs: Path, name: str, roles: dict[str, str]) -> None:
    path = real_logs / name
    log = open_log(path, OPTS)
    ulog = ULog(str(path))
    for role, topic in roles.items():
        data = ulog.get_dataset(topic).data
        n = len(data["timestamp"])
        if role == "altitude":  # rows flagged z_valid = 0 are dropped (none in these logs)
            n = int(data["z_valid"].astype(bool).sum())
        assert len(log[role]) == n, (role, topic)
    assert set(log.streams) == set(roles)
    table = log.metadata.extra["topics"]
    assert {t: row["messages"] for t, row in table.items()} == {
        f"{d.name}:{d.multi_id}": len(d.data["timestamp"]) for d in ulog.data_list
    }
    assert len(log.events) == len(ulog.logged_messages)


@pytest.mark.parametrize(
    ("folder", "duplicates"), [("ansfl_vertical_path_1", 0), ("ansfl_vertical_path_7", 1)]
)
def test_ansfl_csv_counts_equal_pandas(real_logs: Path, folder: str, duplicates: int) -> None:
    imu_csv, gt_csv = real_logs / folder / "IMU_1.csv", real_logs / folder / "GT.csv"
    log = open_log(imu_csv, ImportOptions(progress=False, mapping=MAP))
    imu, gt = pd.read_csv(imu_csv), pd.read_csv(gt_csv)
    assert int(imu["time"].duplicated().sum()) == duplicates  # the map keeps the first of each
    assert len(log["imu"]) == len(log["attitude"]) == len(imu) - duplicates
    assert len(log["altitude"]) == len(gt)
