"""``flightlog convert`` from DataFlash and tlog files to every writer, and back (a round trip).

Each real ArduPilot log with an IMU is converted with the real command to MCAP,
a ROS 1 bag, ROS 2 bags (sqlite3 and mcap storage) and the canonical CSV, then
read back: every stream the target can hold has the same samples, times and
values.  ``flightlog replay`` runs on each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from flightlog.importers import ImportOptions, open_log
from flightlog.run.replay import replay_log

OPTS = ImportOptions(progress=False)
LOGS = (
    "dronekit-la-testdata_log171.bin",
    "ADGFuzz_sitl_copter_00000001.BIN",
    "dronekit-python_flight.tlog",
)
TARGETS = {  # format -> output name, streams it carries back
    "mcap": ("out.mcap", ("imu", "attitude", "altitude", "controller")),
    "bag": ("out.bag", ("imu", "attitude", "altitude", "controller")),
    "ros2bag": ("out_bag2", ("imu", "attitude", "altitude", "controller")),
    "ros2bag-mcap": ("out_bag2m", ("imu", "attitude", "altitude", "controller")),
    # the canonical CSV is ticked on the IMU: the other streams are checked below
    "csv": ("out.csv", ("imu",)),
}


@pytest.fixture(scope="module", params=LOGS)
def source(request: pytest.FixtureRequest, real_logs: Path) -> Path:
    return real_logs / "ardupilot" / request.param


@pytest.mark.parametrize("fmt", TARGETS)
def test_convert_round_trip(
    source: Path, fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    name, carried = TARGETS[fmt]
    out = tmp_path / name
    code = main(["convert", str(source), str(out), "--format", fmt])
    stdout, _ = capsys.readouterr()
    assert code == 0 and f"wrote {out}" in stdout
    original, back = open_log(source, OPTS), open_log(out, OPTS)
    for role in carried:
        if role not in original:
            continue
        a, b = original[role], back[role]
        assert len(b) == len(a), role
        np.testing.assert_allclose(b["t"], a["t"], rtol=0, atol=1e-9, err_msg=role)  # ns stamps
        for col in a.columns[1:]:
            np.testing.assert_allclose(b[col], a[col], rtol=1e-12, atol=0, err_msg=f"{role}.{col}")
    if fmt != "csv":
        assert back.metadata.start_ns == original.metadata.start_ns
    elif "controller" in original:  # motor commands u_i, the last value at or before each row
        ctl, t_imu = original["controller"], original["imu"]["t"].to_numpy()
        k = np.searchsorted(ctl["t"].to_numpy(), t_imu, side="right") - 1
        assert list(back["controller"].columns) == list(ctl.columns)
        for col in ctl.columns[1:]:
            want = np.where(k >= 0, ctl[col].to_numpy()[np.maximum(k, 0)], np.nan)
            np.testing.assert_allclose(back["controller"][col], want, rtol=1e-12, err_msg=col)


def test_replay_runs_on_each(source: Path) -> None:
    log = open_log(source, OPTS)
    result = replay_log(log)
    t_imu = log["imu"]["t"].to_numpy()
    # every IMU tick, those before the first attitude sample included (issue 13 item 3: the
    # complementary filter, run back from that sample, gives their attitude)
    assert len(result.trace) == len(t_imu)
    assert np.isfinite(result.trace["gamma_a"]).all()
    # the logged motor commands u_i are normalised, the Trace's f_i newtons: never compared
    assert "controller" in log and result.comparison == {}
