"""Every real log and every sample gets the verdict a person reading it would give.

Each case below says what a person sees when they open the log (its own modes and
messages, its motor outputs, its altitude, its IMU) and so what the verdict must be;
the sources are ``shared/real_logs/SOURCES.md`` and ``ardupilot/SOURCES.md``, and
what the file itself holds (checked here independently of :mod:`flightlog.log.verdict`
where the evidence is a plain fact of the file: a message, an EV record, a range).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flightlog.importers import ImportOptions, open_log
from flightlog.log.types import FlightLog
from flightlog.log.verdict import G, judge

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"
ANSFL = ImportOptions(mapping=SAMPLES / "maps" / "ansfl.toml")


def _open(real_logs: Path, rel: str) -> FlightLog:
    return open_log(real_logs / rel, ANSFL if rel.startswith("ansfl") else None)


def _messages(log: FlightLog) -> list[str]:
    return [e.text for e in log.events if e.kind == "message"]


# (file, verdict, why a person says so)
REAL = [
    (
        "test.ulg",
        "powered flight",
        "PX4 armed in Stabilized; its own messages say 'Takeoff detected' twice and "
        "'Landing detected' twice, then 'Disarmed by landing': short hops under power "
        "(the local position rises under 0.2 m, so the altitude alone would not say it)",
    ),
    (
        "sample.ulg",
        "handling",
        "a disarmed AUAV-X2.1 board rotated by hand for about 8 s (rates up to 3.3 rad/s, "
        "|a| 6.7-14.2 m/s^2, never near 0), then lying still: no flight, no fall",
    ),
    (
        "ardrone_imu.bag",
        "handling",
        "an AR.Drone airframe with no rotor vibration, tilted and rolled by hand for 92 s; "
        "at 21.4 s a toss and a 0.44 s free fall ending in a 42.5 m/s^2 catch: a drop "
        "inside handling, motors never on, so not a hand launch",
    ),
    (
        "ansfl_vertical_path_1/IMU_1.csv",
        "powered flight",
        "a DJI Phantom flown outdoors on a vertical path: RTK height 7.7-29.7 m, heavy "
        "rotor vibration; its 0.2 g phases are powered descents, not falls",
    ),
    (
        "ansfl_vertical_path_7/IMU_1.csv",
        "powered flight",
        "the same vehicle 1-4 m above the ground, climbing and descending under power",
    ),
    (
        "ardupilot/dronekit-la-testdata_log171.bin",
        "powered flight",
        "ArduCopter 3.3 in LOITER then ACRO; EV ARMED at 61 s, NOT_LANDED at 71 s, RCOU "
        "motors running, CTUN altitude up to 11 m, ends hitting the ground: a powered "
        "flight (that crashed), not a throw",
    ),
    (
        "ardupilot/ADGFuzz_sitl_copter_00000001.BIN",
        "bench",
        "an ArduCopter SITL ('RC Protocol: SITL') in STABILIZE then AUTO with a mission "
        "upload timeout: it never arms or takes off (altitude within 0.1 m, IMU still)",
    ),
    (
        "ardupilot/diaven-LogAnalyzer_sample01.bin",
        "powered flight",
        "ArduCopter 4.0.2 with no IMU records, but EV ARMED at 69 s, NOT_LANDED at 72 s, "
        "LAND_COMPLETE at 111 s and DISARMED: a short low flight (altitude about 1 m)",
    ),
    (
        "ardupilot/dronekit-python_flight.tlog",
        "powered flight",
        "an APM Copter quadrotor in STABILIZE/LOITER/AUTO/RTL, servo outputs running for "
        "minutes, relative altitude up to 13 m; its telemetry IMU at 2.7 Hz has two "
        "samples in its only 'free fall', which is no fall",
    ),
    (
        "ardupilot/cuav_flight.tlog",
        "powered flight",
        "an ArduPlane QuadPlane: 'Throttle armed', 'Takeoff height set to 3.0m', "
        "'Starting height reached 3.0', transitions; altitude 0-105 m",
    ),
]


@pytest.mark.parametrize(("rel", "kind", "why"), REAL, ids=[r[0] for r in REAL])
def test_real_log_verdict(real_logs: Path, rel: str, kind: str, why: str) -> None:
    log = _open(real_logs, rel)
    v = judge(log)
    assert v.kind == kind, f"{rel}: {why}; got {v.headline()}"
    assert v.evidence, "a verdict names its evidence"
    assert v.headline().startswith(f"verdict: {kind} (")
    assert not v.is_throw  # no real log here is a throw (SOURCES.md: none was found)


def test_test_ulg_evidence_is_its_own_messages(real_logs: Path) -> None:
    log = _open(real_logs, "test.ulg")
    said = [m for m in _messages(log) if "Takeoff detected" in m or "Landing detected" in m]
    assert len(said) == 4  # SOURCES.md: two of each
    v = judge(log)
    assert v.confidence == "high"
    assert any("Takeoff detected" in e for e in v.evidence)


def test_ardrone_drop_is_found_and_checked(real_logs: Path) -> None:
    """The fall SOURCES.md describes (|a| < 2 m/s^2 from 21.42 to 21.86 s) is the one found,
    with the push before it and the catch after it; the verdict stays handling."""
    log = _open(real_logs, "ardrone_imu.bag")
    imu = log["imu"]
    a = np.linalg.norm(imu[["acc_x", "acc_y", "acc_z"]].to_numpy(), axis=1)
    t = imu["t"].to_numpy()
    low = t[(a < 2.0) & (t > 21.0) & (t < 22.5)]
    v = judge(log)
    checked = [f for f in v.falls if f.checked]
    assert len(checked) == 1
    f = checked[0]
    assert f.start <= low[0] + 0.05 and f.end >= low[-1] - 0.05
    assert f.push is not None and f.impact is not None and f.impact > 3 * G
    assert any("drop or toss" in e for e in v.evidence)


def test_tlog_two_sample_fall_is_not_a_fall(real_logs: Path) -> None:
    log = _open(real_logs, "ardupilot/dronekit-python_flight.tlog")
    falls = judge(log).falls
    assert falls and all(not f.checked for f in falls)
    assert all(f.samples < 5 for f in falls)


def test_log171_flight_words_are_in_the_file(real_logs: Path) -> None:
    log = _open(real_logs, "ardupilot/dronekit-la-testdata_log171.bin")
    names = {e["name"] for e in log.metadata.extra["ev"]}
    assert {"ARMED", "NOT_LANDED"} <= names
    u = log["controller"][["u_1", "u_2", "u_3", "u_4"]].to_numpy()
    assert np.nanmean(u, axis=1).max() > 0.3  # RCOU: the motors ran
    v = judge(log)
    assert v.confidence == "high"
    # the only low-g phase is under power, so not taken for a fall of a throw
    assert all(f.motors is True for f in v.falls)


SIMULATED = {"paper-test-1", "paper-test-2", "failed-low-release"}
SAMPLE_FILES = [
    *sorted(
        p
        for p in SAMPLES.iterdir()
        if p.name.split(".")[0] in SIMULATED
        and p.suffix in {".mcap", ".bag", ".csv", ".ros2", ".ros2-mcap"}
    ),
    SAMPLES / "synthetic-throw.csv",
]


@pytest.mark.parametrize("path", SAMPLE_FILES, ids=[p.name for p in SAMPLE_FILES])
def test_samples_are_throws(path: Path) -> None:
    """Every sample is a simulated hand launch: a push, a ballistic fall, the motors on."""
    v = judge(open_log(path))
    assert v.is_throw, v.headline()
    fall = next(f for f in v.falls if f.checked and f.push is not None)
    if fall.dv is not None:  # ballistic: the vertical speed fell by about g T
        assert fall.dv == pytest.approx(-G * fall.duration, rel=0.5)
    assert fall.push is not None and fall.push > 1.5 * G


@pytest.mark.parametrize(("name", "armed"), [("test.ulg", True), ("sample.ulg", False)])
def test_px4_arming_is_read_as_pyulog_reads_it(real_logs: Path, name: str, armed: bool) -> None:
    """vehicle_status.arming_state, read here with pyulog itself: 2 (armed) in test.ulg,
    0 throughout in sample.ulg (SOURCES.md); the verdict cites it."""
    from pyulog import ULog

    ulog = ULog(str(real_logs / name), ["vehicle_status"], disable_str_exceptions=False)
    states = ulog.get_dataset("vehicle_status").data["arming_state"]
    assert (2 in set(states.tolist())) is armed
    v = judge(_open(real_logs, name))
    want = "vehicle_status: armed at" if armed else "vehicle_status: never armed"
    assert any(e.startswith(want) for e in v.evidence), v.evidence
    if not armed:
        assert v.confidence == "high"


def test_log171_ground_contact_comes_from_its_altitude(real_logs: Path) -> None:
    """log171 flies in ACRO up to about 11 m and comes down hard: CTUN.Alt, level before the
    EV ARMED at 61 s, returns to that level at about 228 s while descending fast.  Its
    ground contact is that (a crash), not "unknown"; the logs that start in the air
    (ansfl) or never climb (test.ulg) keep theirs unknown."""
    from flightlog.log.verdict import on_ground_until
    from flightlog.run.outcome import CONTACT_HEIGHT, ground_from_altitude

    log = _open(real_logs, "ardupilot/dronekit-la-testdata_log171.bin")
    t_armed = next(e["t"] for e in log.metadata.extra["ev"] if e["name"] == "ARMED")
    assert on_ground_until(log) == pytest.approx(t_armed)
    alt = log["altitude"]
    t, z = alt["t"].to_numpy(), alt["z"].to_numpy()
    level = float(np.median(z[t <= t_armed]))
    top = int(np.argmax(z))
    back = top + int(np.argmax(z[top:] <= level + CONTACT_HEIGHT))  # walking the samples
    g = ground_from_altitude(log, on_ground_until(log))
    assert g is not None and g.crashed and g.t_contact == pytest.approx(t[back])
    assert 227.0 < g.t_contact < 230.0 and g.impact_speed is not None and g.impact_speed > 2.0
    for rel in ("test.ulg", "ansfl_vertical_path_7/IMU_1.csv"):
        other = _open(real_logs, rel)
        assert ground_from_altitude(other, on_ground_until(other)) is None


def test_samples_between_two_times_are_the_masks_samples() -> None:
    """The binary search that picks a fall's push and impact windows (and the motors'
    span) gives the samples the whole-log mask gives: repeated times, bounds on a sample,
    bounds outside the log, and a clock out of order or with a NaN (the mask itself)."""
    from flightlog.log.verdict import _Clock

    rng = np.random.default_rng(7)
    t_sorted = np.sort(np.round(rng.uniform(0.0, 5.0, 400), 2))  # many ties
    shuffled = rng.permutation(t_sorted)
    with_nan = t_sorted.copy()
    with_nan[50] = np.nan
    for t in (t_sorted, shuffled, with_nan):
        clock = _Clock(t)
        assert clock.ordered == (t is t_sorted)
        x = np.arange(len(t), dtype=np.float64)
        for lo, hi in [(1.0, 2.0), (t[10], t[10]), (-1.0, 0.5), (4.9, 9.0), (3.0, 2.0)]:
            for open_lo in (False, True):
                for open_hi in (False, True):
                    keep = ((t > lo) if open_lo else (t >= lo)) & (
                        (t < hi) if open_hi else (t <= hi)
                    )
                    got = clock.between(x, lo, hi, open_lo=open_lo, open_hi=open_hi)
                    np.testing.assert_array_equal(got, x[keep])
