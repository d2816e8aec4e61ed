"""One contract for every importer: every sample format and every real recording, the same checks.

Each case is opened with :func:`flightlog.importers.open_log`, as users do, and must give

* **time**: every stream's ``t`` finite and strictly increasing, the earliest sample at
  exactly 0; the log's events finite and in time order, and allowed before 0 (below);
* **columns**: known roles only, ``t`` first, the role's canonical columns
  (:data:`flightlog.log.types.STREAM_COLUMNS`), every column float64, IMU values finite,
  attitude quaternions of unit norm, controller columns named as in the Trace or as
  the documented normalised motor commands ``u_i`` in [0, 1]
  (:data:`flightlog.log.types.MOTOR_COMMANDS`: ArduPilot's ``RCOU`` are neither newtons
  like the Trace's ``f_i`` nor rad/s like its ``omega_i``);
* **gravity**: on every *still* window (below) the mean specific force has
  ``|a|`` within 3 % of 9.81 m/s^2, and, turned into the world by the log's own
  attitude (sampled at or before each IMU sample), its world z component is within
  3 % of +9.81 (ENU up: the accelerometer reads specific force, a vehicle at rest
  pushes up);
* **turning**: the attitude turns at the rate the gyro measures: over intervals between
  attitude samples (at most 0.1 s apart, mean gyro above 0.5 rad/s) the body rate
  ``rotvec(q_k^-1 q_k+1) / dt`` points along the mean gyro (median cosine >= 0.95)
  and has its size (least-squares gain within 10 % of 1).  Level rest cannot show a
  swapped quaternion order (identity read as xyzw is 180 deg about z, gravity
  unchanged) or a gyro in deg/s; this does.  Telemetry at a few Hz, a vehicle
  that never turns, or receive times that misstate the vehicle's clock get their
  own documented settings per case (:class:`Turning`), never a blanket skip;
* **metadata**: source, format, a topic-map entry for every stream, time source,
  and the absolute start (``start_ns``) where the file records one.

*Events before t = 0.*  ``t = 0`` is the first sample of the streams, the ones
the controller reads: replay ticks from it and every figure's time axis starts
there.  A log records things before that: the firmware banner and the flight
mode at boot (DataFlash ``MSG``/``MODE``, 1-30 ms before the first ``IMU`` on the
two DataFlash cases), the HEARTBEAT mode of a tlog 2.3 s before its first
``RAW_IMU``.  Those keep their true, negative time rather than moving the data's
origin (which would shift every stream, every Trace and every golden of the
format by a banner's lead) or being dropped; figures draw events inside the data's
span, the report lists them all.

*Still* is decided from the log alone and not from the quantity under test:
a 0.5 s window (consecutive from the first IMU sample, at least 5 samples) is
still when ``|gyro|`` stays below 0.05 rad/s and every accelerometer axis's
standard deviation is below 0.1 m/s^2.  A resting MEMS gyro reads its bias and
noise (0.01 rad/s on the AR.Drone bag, 0.006 on ``sample.ulg``); a hand holding
the vehicle, spinning rotors or flight exceed one of the two (the ansfl DJI
logs, powered flight throughout, have no still window at all).  The detector is
this file's own, stricter than the importers' self-test
(:mod:`flightlog.importers.sanity`), so it does not inherit that code's mistakes.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import UTC, datetime
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from controller import TRACE_COLUMNS
from flightlog.importers import ImportOptions, open_log
from flightlog.log.types import MOTOR_COMMANDS, OPTIONAL_COLUMNS, ROLES, STREAM_COLUMNS, FlightLog

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


@dataclass(frozen=True)
class Turning:
    """How the turning check reads one case; the defaults suit logs at 10 Hz and faster.

    Attributes
    ----------
    why : what about the log needs settings other than the defaults (required then).
    max_dt : the longest attitude interval compared [s].
    min_rate : the smallest mean gyro rate of a compared interval [rad/s].
    time_source : the clock the log is opened with for this check: ``header`` for
        telemetry, whose receive times carry the radio link's latency (or a replay's
        speed) while the gyro and the attitude are both stamped by the vehicle.
    turns : False for a log that never turns; the check then asserts that no interval
        reaches ``min_rate`` by the gyro, so the setting cannot hide a log that turns.
    """

    why: str = ""
    max_dt: float = 0.1
    min_rate: float = 0.5
    time_source: str = "log"
    turns: bool = True


@dataclass(frozen=True)
class Case:
    """One file through the contract.

    Attributes
    ----------
    path : ``sample:NAME`` (in ``sample_logs/``) or ``real:NAME`` (in ``../shared/real_logs``).
    fmt : the importer name the metadata must carry (``mcap``, ``ros1bag``, ``ulog``, ...).
    still_s : the still time [s] the detector must find at least (0: the log has none, say why).
    start_utc : ISO prefix of the absolute start as the file documents it, None when the
        file records none (then ``start_ns`` must be 0).
    mapping : a map in ``sample_logs/maps`` to import with (``--mapping``).
    imu_count : IMU samples as the format's own library counts them (``SOURCES.md``).
    attitude_off : why the log's own attitude is known to disagree with its own
        accelerometer when still; then only the sign of world z is checked, the rest holds.
    at_rest_until : still windows after this time [s] may be smooth flight, not rest (a
        simulated hover or landing descent is as quiet as the ground): only earlier ones
        are held to gravity.
    turning : how the turning check reads the log, when the defaults do not fit it.
    """

    path: str
    fmt: str
    still_s: float
    start_utc: str | None = None
    mapping: str | None = None
    imu_count: int | None = None
    attitude_off: str = ""
    at_rest_until: float = float("inf")
    turning: Turning = Turning()


# ---- the cases ------------------------------------------------------------------------------
# To put another importer or file through the contract, add one Case to CASES: its path
# ("sample:..." or "real:..."), the format name its importer writes into the metadata, and
# what you know independently of flightlog (still time the log must contain, documented start,
# the format library's IMU count).  Real recordings are read from ../shared/real_logs (or
# $FLIGHTLOG_REAL_LOGS) and skipped, with the reason, only when that folder is absent.
SAMPLE_FORMATS = {
    ".mcap": "mcap",
    ".bag": "ros1bag",
    ".csv": "csv",
    ".ros2": "ros2bag",
    ".ros2-mcap": "ros2bag",
}
CASES = [
    # simulated throws: on the ground until the grab at 4 s, written at the Unix epoch
    # (start_ns = 0); later still windows are the hover and the landing descent
    *[
        Case(f"sample:{throw}{suffix}", fmt, still_s=3.5, at_rest_until=4.0)
        for throw in ("paper-test-1", "paper-test-2", "failed-low-release")
        for suffix, fmt in SAMPLE_FORMATS.items()
    ],
    Case("sample:synthetic-throw.csv", "csv", still_s=5.0),
    # AR.Drone bag (SOURCES.md section 1): recorded 2012-11-14 15:33:24 UTC, 4308 IMU messages;
    # lies still upright, on its side and inverted for about 29 s in all
    Case(
        "real:ardrone_imu.bag",
        "ros1bag",
        still_s=20.0,
        start_utc="2012-11-14T15:33:24",
        imu_count=4308,
        attitude_off="the drone's on-board orientation is 9-15 deg off its own accelerometer "
        "on the still stretches at 0-6 s and 42-54 s (world z 9.30-9.49 m/s^2; "
        "tests/flightlog/test_attitude.py measures the same); |a| holds",
    ),
    # PX4 ULogs (sections 2, 3): test.ulg logged 2023-10-31 07:42:40 (its on-board file name),
    # rests after landing (7.5-9 s); sample.ulg has no GPS time, lies still from about 8 s
    Case("real:test.ulg", "ulog", still_s=1.0, start_utc="2023-10-31T07:42:40", imu_count=1737),
    Case("real:sample.ulg", "ulog", still_s=55.0, imu_count=17070),
    # ansfl DJI Phantom (sections 4, 5): powered flight throughout, so no still window;
    # path_7 has 2797 rows, one a repeated stamp that the map keeps once
    Case("real:ansfl_vertical_path_1/IMU_1.csv", "csv", 0.0, mapping="ansfl.toml", imu_count=3901),
    Case("real:ansfl_vertical_path_7/IMU_1.csv", "csv", 0.0, mapping="ansfl.toml", imu_count=2796),
    # ArduPilot (ardupilot/SOURCES.md): IMU counts as pymavlink reads them; DataFlash logs
    # have one clock and the importer picks one IMU instance (IMU, IMU2, IMU3 in log171,
    # 11916 each; IMU records with I = 0 and I = 1 in ADGFuzz, 363 each, 726 in all).
    # Start times: pymavlink's DFReader clock (GPS based) at the first IMU record, put on
    # UTC with the leap seconds of the date (pymavlink always takes 18; 2015 had 17, IERS).
    # Still: pymavlink's raw IMU records through this file's detector.
    # diaven-LogAnalyzer_sample01.bin has no IMU records at all: it is not a case here
    # (tests/flightlog/test_ardupilot_import.py checks that it is refused clearly).
    # log171: 61.1 s still before take-off: at rest 0-2.5 s, moved about 2.5-17.5 s
    # (|gyro| up to 1.1 rad/s), at rest 17.5-71 s but for a knock at 63-64 s; RCOU leaves
    # the 1000 us idle pulse at 71.6 s.  DFReader's first IMU is at 23:43:50.72 with 18
    # leap seconds, so 23:43:51.72 UTC
    Case(
        "real:ardupilot/dronekit-la-testdata_log171.bin",
        "dataflash",
        still_s=60.0,
        start_utc="2015-11-21T23:43:51",
        imu_count=11916,
    ),
    # ADGFuzz: SITL on the ground for all of its 14.5 s (|gyro| <= 0.0005 rad/s, every
    # accelerometer axis within 0.003 m/s^2; RCOU at 1000 us throughout): still, never
    # turning.  Its attitude moves anyway, without rotation: EKF3 yaw steps 20 deg at its
    # "initial yaw alignment" (2.41 s) and drifts 16 deg as it converges (6.5-12.7 s)
    Case(
        "real:ardupilot/ADGFuzz_sitl_copter_00000001.BIN",
        "dataflash",
        still_s=14.0,
        start_utc="2025-08-21T10:57:57",
        imu_count=363,
        turning=Turning("SITL resting on the ground: |gyro| <= 0.0005 rad/s", turns=False),
    ),
    # telemetry: RAW_IMU at a few Hz over a radio link, so no 0.5 s window has 5 samples.
    # Start: pymavlink's receive time of the first RAW_IMU (the default clock); dronekit's
    # agrees with the vehicle's GPS time (SYSTEM_TIME) to 0.16 s
    Case(
        "real:ardupilot/dronekit-python_flight.tlog",
        "tlog",
        0.0,
        start_utc="2015-07-05T00:26:45",
        turning=Turning(
            "RAW_IMU and ATTITUDE at 2.9 Hz (0.34 s apart on the vehicle's clock, 95 % "
            "within 0.49 s); receive times add the link's latency (gain 1.10 on them, "
            "1.02 on the vehicle's)",
            max_dt=0.5,
            time_source="header",
        ),
    ),
    # cuav: the vehicle's clock runs 4.63x as fast as the receive clock (a replay recorded
    # on 2016-11-12; the vehicle's GPS time says the flight was on 2016-09-07): the
    # default start is the receive clock's, as pymavlink reads it
    Case(
        "real:ardupilot/cuav_flight.tlog",
        "tlog",
        0.0,
        start_utc="2016-11-12T23:45:46",
        turning=Turning(
            "the vehicle's clock runs 4.63x the receive clock (a replay); on its own clock "
            "ATTITUDE at 1.9 Hz (0.50-0.56 s apart), RAW_IMU at 1 Hz, and a plane "
            "banking gently (|gyro| <= 0.66 rad/s: no 0.5-s interval reaches 0.5 rad/s)",
            max_dt=0.6,
            min_rate=0.3,
            time_source="header",
        ),
    ),
]

G = 9.81
GRAVITY_TOLERANCE = 0.03
STILL_WINDOW = 0.5  # [s]
STILL_MIN_SAMPLES = 5
STILL_GYRO = 0.05  # [rad/s], largest |gyro| in a still window
STILL_ACC_SD = 0.1  # [m/s^2], largest per-axis standard deviation in a still window


def _resolve(case: Case, request: pytest.FixtureRequest) -> Path:
    kind, _, name = case.path.partition(":")
    if kind == "sample":
        return SAMPLES / name
    real: Path = request.getfixturevalue("real_logs")  # skips, saying why, when absent
    return real / name


@cache
def _open(path: Path, mapping: str | None, time_source: str = "log") -> FlightLog:
    options = ImportOptions(
        progress=False,
        mapping=SAMPLES / "maps" / mapping if mapping else None,
        time_source=time_source,
    )
    return open_log(path, options)


def _log(
    case: Case, request: pytest.FixtureRequest, time_source: str = "log"
) -> tuple[Path, FlightLog]:
    path = _resolve(case, request)
    assert path.exists(), f"{path} is missing"
    return path, _open(path, case.mapping, time_source)


ids = [c.path.split(":", 1)[1] for c in CASES]
each = pytest.mark.parametrize("case", CASES, ids=ids)


@each
def test_time_starts_at_zero_and_increases(case: Case, request: pytest.FixtureRequest) -> None:
    _, log = _log(case, request)
    assert log.streams and "imu" in log
    starts = []
    for role, df in log.streams.items():
        t = df["t"].to_numpy()
        assert len(t) > 0, role
        assert np.isfinite(t).all(), role
        steps = np.diff(t)
        assert (steps > 0).all(), f"{role}: t not increasing at row {int(np.argmin(steps > 0)) + 1}"
        starts.append(t[0])
    assert min(starts) == 0.0
    te = np.array([e.t for e in log.events], dtype=np.float64)
    assert np.isfinite(te).all()  # before 0 allowed: see the module docstring
    assert (np.diff(te) >= 0).all(), (
        f"events out of time order at {int(np.argmin(np.diff(te) >= 0)) + 1}"
    )


@each
def test_canonical_columns_and_dtypes(case: Case, request: pytest.FixtureRequest) -> None:
    _, log = _log(case, request)
    for role, df in log.streams.items():
        assert role in ROLES, role
        cols = list(df.columns)
        assert cols[0] == "t" and len(set(cols)) == len(cols), (role, cols)
        missing = [c for c in STREAM_COLUMNS[role] if c not in cols]
        assert not missing, f"{role}: missing {missing}"
        wrong = {c: str(d) for c, d in df.dtypes.items() if d != np.float64}
        assert not wrong, f"{role}: not float64: {wrong}"
        if role in ("pilot",):
            assert set(cols[1:]) & set(OPTIONAL_COLUMNS[role]), f"{role}: no reference column"
        if role == "controller":
            named = set(TRACE_COLUMNS) | set(MOTOR_COMMANDS)
            assert set(cols[1:]) <= named, set(cols[1:]) - named
            u = df[[c for c in cols if c in MOTOR_COMMANDS]].to_numpy()
            assert not ((u < 0.0) | (u > 1.0)).any(), "motor commands u_i outside [0, 1]"
    imu = log["imu"][list(STREAM_COLUMNS["imu"])].to_numpy()
    assert np.isfinite(imu).all()
    if case.imu_count is not None:
        assert len(imu) == case.imu_count
    if "attitude" in log:
        q = log["attitude"][list(STREAM_COLUMNS["attitude"])].to_numpy()
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)


def still_windows(t: np.ndarray, acc: np.ndarray, gyro: np.ndarray) -> list[np.ndarray]:
    """Index arrays of the still windows (see the module docstring)."""
    bins = np.floor((t - t[0]) / STILL_WINDOW).astype(np.int64)
    edges = np.flatnonzero(np.diff(bins)) + 1
    out = []
    for idx in np.split(np.arange(len(t)), edges):
        if len(idx) < STILL_MIN_SAMPLES:
            continue
        if np.linalg.norm(gyro[idx], axis=1).max() < STILL_GYRO and (
            acc[idx].std(axis=0).max() < STILL_ACC_SD
        ):
            out.append(idx)
    return out


@each
def test_gravity_on_still_segments(case: Case, request: pytest.FixtureRequest) -> None:
    _, log = _log(case, request)
    imu = log["imu"]
    t = imu["t"].to_numpy()
    acc = imu[["acc_x", "acc_y", "acc_z"]].to_numpy()
    gyro = imu[["gyro_x", "gyro_y", "gyro_z"]].to_numpy()
    windows = still_windows(t, acc, gyro)
    windows = [w for w in windows if t[w[-1]] <= case.at_rest_until]
    found = sum(t[w[-1]] - t[w[0]] + np.median(np.diff(t[w])) for w in windows)
    assert found >= case.still_s, f"still for {found:.2f} s, expected >= {case.still_s} s"
    if case.still_s == 0.0:
        return
    att = log["attitude"]
    ta = att["t"].to_numpy()
    qs = att[["q_x", "q_y", "q_z", "q_w"]].to_numpy()  # scipy is scalar last
    bad_norm, bad_up = [], []
    for w in windows:
        mean = acc[w].mean(axis=0)
        if abs(np.linalg.norm(mean) - G) > GRAVITY_TOLERANCE * G:
            bad_norm.append((round(t[w[0]], 2), round(float(np.linalg.norm(mean)), 3)))
        k = np.searchsorted(ta, t[w], side="right") - 1  # attitude at or before each sample
        if (k < 0).any():
            continue  # no attitude yet (test.ulg's starts 3.4 s in)
        world_z = float(Rotation.from_quat(qs[k]).apply(acc[w])[:, 2].mean())
        if case.attitude_off:
            ok = world_z > 0.0  # the sign still tells a frame mistake (NED/FRD read as ENU/FLU)
        else:
            ok = abs(world_z - G) <= GRAVITY_TOLERANCE * G
        if not ok:
            bad_up.append((round(t[w[0]], 2), round(world_z, 3)))
    assert not bad_norm, f"|a| [m/s^2] off 9.81 by more than 3 % at (t, |a|): {bad_norm}"
    assert not bad_up, f"world z [m/s^2] off +9.81 at (t, world z): {bad_up}"


TURN_MIN_INTERVALS = 5


@each
def test_attitude_turns_at_the_gyro_rate(case: Case, request: pytest.FixtureRequest) -> None:
    turn = case.turning
    assert turn.why or turn == Turning(), "a case with its own turning settings says why"
    _, log = _log(case, request, turn.time_source)
    if "attitude" not in log:
        return
    imu, att = log["imu"], log["attitude"]
    t = imu["t"].to_numpy()
    gyro = imu[["gyro_x", "gyro_y", "gyro_z"]].to_numpy()
    ta = att["t"].to_numpy()
    r = Rotation.from_quat(att[["q_x", "q_y", "q_z", "q_w"]].to_numpy())
    dt = np.diff(ta)
    w_att = (r[:-1].inv() * r[1:]).as_rotvec() / dt[:, None]  # body rate, FLU
    # the gyro's mean over each attitude interval, from its trapezoidal integral
    integral = np.concatenate(
        [np.zeros((1, 3)), np.cumsum(0.5 * (gyro[1:] + gyro[:-1]) * np.diff(t)[:, None], axis=0)]
    )
    at = np.stack([np.interp(ta, t, integral[:, i]) for i in range(3)], axis=1)
    w_gyro = np.diff(at, axis=0) / dt[:, None]
    use = (ta[:-1] >= t[0]) & (ta[1:] <= t[-1]) & (dt <= turn.max_dt)
    use &= np.linalg.norm(w_gyro, axis=1) > turn.min_rate
    if not turn.turns:
        assert use.sum() == 0, f"{use.sum()} turning intervals in a log said not to turn"
        return
    assert use.sum() >= TURN_MIN_INTERVALS, f"only {use.sum()} turning intervals"
    a, g = w_att[use], w_gyro[use]
    cos = np.sum(a * g, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(g, axis=1))
    gain = float(np.sum(a * g) / np.sum(g * g))
    assert np.median(cos) >= 0.95, f"attitude rate vs gyro: median cosine {np.median(cos):.3f}"
    assert abs(gain - 1.0) <= 0.1, f"attitude rate / gyro: gain {gain:.3f}"


@each
def test_metadata_is_complete(case: Case, request: pytest.FixtureRequest) -> None:
    path, log = _log(case, request)
    meta = log.metadata
    assert meta.source == str(path)
    assert meta.format == case.fmt
    for role in log.streams:
        assert isinstance(meta.topic_map.get(role), str) and meta.topic_map[role], role
    assert meta.time_source in ("log", "header")
    assert isinstance(meta.start_ns, int) and meta.start_ns >= 0
    if case.start_utc is None:
        assert meta.start_ns == 0
    else:
        start = datetime.fromtimestamp(meta.start_ns / 1e9, tz=UTC).isoformat()
        assert start.startswith(case.start_utc), start
