"""PX4 ULogs as they come (issue 13, items 3 and 4), rebuilt from the real test.ulg with
pyulog's own writer: a sample stamped 0 (pyulog's sample_px4_events.ulg has one in
manual_control_setpoint), a boot clock on the Unix epoch (every SITL log), and the
first 3.4 s of test.ulg, before its first vehicle_attitude sample."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pyulog import ULog

from flightlog.errors import FlightlogWarning
from flightlog.importers import ImportOptions, open_log
from flightlog.run.replay import replay
from flightlog.writers import write_log

OPTS = ImportOptions(progress=False)
EPOCH_2026_US = 1_772_323_200_123_457  # 2026-03-01T00:00:00.123457Z: boot clock on the epoch


def _rewrite(src: Path, dst: Path, edit: Any) -> Path:
    ulog = ULog(str(src))
    edit(ulog)
    ulog.write_ulog(str(dst))
    return dst


def _prepend_zero_sample(ulog: Any, topic: str = "manual_control_setpoint") -> None:
    d = next(x for x in ulog.data_list if x.name == topic)
    for k, v in d.data.items():
        d.data[k] = np.concatenate([np.zeros(1, v.dtype), v])


def test_a_sample_stamped_zero_is_ignored(real_logs: Path, tmp_path: Path) -> None:
    good = open_log(real_logs / "test.ulg", OPTS)
    bad_path = _rewrite(real_logs / "test.ulg", tmp_path / "zero.ulg", _prepend_zero_sample)
    assert ULog(str(bad_path)).get_dataset("manual_control_setpoint").data["timestamp"][0] == 0
    log = open_log(bad_path, OPTS)
    assert log.duration == pytest.approx(good.duration, abs=1e-9)  # not 3.3 s longer
    assert len(log["pilot"]) == len(good["pilot"]) == 46
    for role in good.streams:
        np.testing.assert_array_equal(log[role].to_numpy(), good[role].to_numpy())
    assert any(
        w.startswith("manual_control_setpoint:0: 1 stamped 0") for w in log.metadata.warnings
    )
    # the topic table keeps pyulog's count: the outlier is in the file
    assert log.metadata.extra["topics"]["manual_control_setpoint:0"]["messages"] == 47
    # and a converted copy carries the right span, not the outlier
    with pytest.warns(FlightlogWarning, match="stick_roll"):  # raw sticks: no ROS field
        written = write_log(log, tmp_path / "zero.mcap")
    back = open_log(written, OPTS)
    assert back.duration == pytest.approx(good.duration, abs=1e-6)


def _shift_to_epoch(ulog: Any) -> None:
    shift = EPOCH_2026_US - int(ulog.start_timestamp)
    ulog._start_timestamp += shift
    for d in ulog.data_list:
        for key in ("timestamp", "timestamp_sample"):
            if key in d.data:
                d.data[key] = d.data[key] + np.uint64(shift)
    for m in ulog.logged_messages:
        m.timestamp += shift


def test_times_on_a_2026_epoch_lose_no_precision(real_logs: Path, tmp_path: Path) -> None:
    """A SITL-like clock: stamps near 1.77e15 us, whose float seconds step by 0.24 us."""
    ref = open_log(real_logs / "test.ulg", OPTS)
    path = _rewrite(real_logs / "test.ulg", tmp_path / "epoch.ulg", _shift_to_epoch)
    raw = ULog(str(path)).get_dataset("sensor_combined").data["timestamp"]
    assert int(raw[0]) > 1_772_000_000_000_000
    log = open_log(path, OPTS)
    for role in ref.streams:  # the differences are those of the original file, exactly
        np.testing.assert_array_equal(log[role]["t"].to_numpy(), ref[role]["t"].to_numpy())
    # what subtracting float seconds would have done
    naive = raw.astype(np.float64) * 1e-6 - float(raw[0]) * 1e-6
    exact = (raw.astype(np.int64) - int(raw[0])) * 1e-6
    assert np.abs(naive - exact).max() > 5e-8
    assert [e.t for e in log.events] == [e.t for e in ref.events]


def test_the_first_seconds_before_the_logged_attitude_are_replayed(real_logs: Path) -> None:
    """test.ulg's vehicle_attitude starts 3.4 s after the IMU; the 108 m/s^2 knock at 2.4 s
    is in those seconds and used to be cut from the replay."""
    log = open_log(real_logs / "test.ulg", OPTS)
    first_q = float(log["attitude"]["t"].iloc[0])
    assert first_q > 3.3
    result = replay(real_logs / "test.ulg", options=OPTS)
    t = result.trace.time
    assert t[0] == pytest.approx(float(log["imu"]["t"].iloc[0]))
    assert len(t) == len(log["imu"])  # every IMU tick
    acc_norm = result.trace["acc_norm"]
    assert acc_norm[t < first_q].max() > 100.0  # the knock is in the replay
    assert any("complementary filter" in w and "before the first" in w
               for w in result.log.metadata.warnings)  # fmt: skip
    # the filled attitude joins the logged one without a jump
    q = np.column_stack([result.trace[c] for c in ("q_w", "q_x", "q_y", "q_z")])
    i = int(np.searchsorted(t, first_q))
    assert abs(float(np.dot(q[i - 1], q[i]))) > np.cos(np.radians(2.0) / 2)
