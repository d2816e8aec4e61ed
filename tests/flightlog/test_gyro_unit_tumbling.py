"""No "deg/s" warning on a rad/s gyro that tumbles (issue 26).

On ``benchmarks/bench_replay.py``'s synthetic 10-minute flight (throws back to back: fast
spins between short still segments, the vehicle tumbling under thrust along body z) the
still-segment test voted deg/s 68 times to 0 and the gravity self-test warned "the gyro
looks like deg/s (confidence medium)": the gyro shrunk 57-fold predicts no turn, and so
"fits" every pair of still segments the vehicle ends as it began.  Checked here on that
flight, on the simulated tumbling throw of the paper's test 2 (the plant's IMU: physically
consistent), and, so that the fix is not a test switched off, on the same data with the
gyro really in deg/s.
"""

from __future__ import annotations

import numpy as np
import pytest

from flightlog.importers.sanity import gravity_self_test
from flightlog.log.synthetic import synthetic_session
from flightlog.log.types import FlightLog, LogMetadata, make_stream


def _log(df: object, attitude: bool, gyro_scale: float = 1.0) -> FlightLog:
    t = df["t"].to_numpy()  # type: ignore[index]
    imu = make_stream(
        t,
        **{c: df[c].to_numpy() for c in ("acc_x", "acc_y", "acc_z")},  # type: ignore[index]
        **{c: gyro_scale * df[c].to_numpy() for c in ("gyro_x", "gyro_y", "gyro_z")},  # type: ignore[index]
    )
    streams = {"imu": imu}
    if attitude:
        streams["attitude"] = make_stream(
            t,
            **{c: df[c].to_numpy() for c in ("q_w", "q_x", "q_y", "q_z")},  # type: ignore[index]
        )
    return FlightLog(streams, LogMetadata(source="synthetic", format="synthetic"))


@pytest.fixture(scope="module")
def session() -> object:
    """bench_replay's input: 10 minutes at 1 kHz."""
    return synthetic_session(600.0, 1000.0)


@pytest.mark.parametrize("attitude", [False, True], ids=["imu-only", "with-attitude"])
def test_the_bench_flight_in_rad_s_gets_no_unit_warning(session: object, attitude: bool) -> None:
    res = gravity_self_test(_log(session, attitude))
    assert not any("gyro" in w for w in res.warnings), res.warnings
    assert res.gyro_unit["votes"].get("still segments") != "deg/s", res.gyro_unit
    assert res.gyro_unit["verdict"] in ("rad/s", "unknown")


@pytest.mark.parametrize("attitude", [False, True], ids=["imu-only", "with-attitude"])
def test_the_bench_flight_in_deg_s_is_still_caught(session: object, attitude: bool) -> None:
    res = gravity_self_test(_log(session, attitude, gyro_scale=np.degrees(1.0)))
    assert res.gyro_unit["verdict"] == "deg/s", res.gyro_unit
    assert any('set gyro unit = "deg/s"' in w for w in res.warnings)


@pytest.fixture(scope="module")
def tumbling() -> FlightLog:
    """The paper's test 2 flown by the plant: a throw that tumbles (roll past 140 deg twice,
    3.6 yaw turns, inverted), its IMU as the plant's sensor model gives it."""
    from controller import ControllerParams
    from flightlog.run.to_log import result_to_log
    from plant.builtin import paper_test_2
    from sim import simulate

    return result_to_log(simulate(paper_test_2(), ControllerParams(), seed=2), controller=False)


@pytest.mark.parametrize("attitude", [False, True], ids=["imu-only", "with-attitude"])
def test_a_simulated_tumbling_throw(tumbling: FlightLog, attitude: bool) -> None:
    streams = {"imu": tumbling["imu"]}
    if attitude:
        streams["attitude"] = tumbling["attitude"]
    log = FlightLog(streams, LogMetadata(source="sim", format="synthetic"))
    assert np.linalg.norm(log["imu"][["gyro_x", "gyro_y", "gyro_z"]], axis=1).max() > 5.0
    res = gravity_self_test(log)
    assert not any("gyro" in w for w in res.warnings), res.warnings
    scaled = log["imu"].copy()
    scaled[["gyro_x", "gyro_y", "gyro_z"]] *= np.degrees(1.0)
    bad = gravity_self_test(FlightLog({**streams, "imu": scaled}, log.metadata))
    assert bad.gyro_unit["verdict"] == "deg/s", bad.gyro_unit
