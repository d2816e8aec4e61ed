"""What ArduPilot's DataFlash logs and MAVLink telemetry logs share: vehicles, modes, motors, time.

* The vehicle type (which sets the mode names: ArduCopter mode 18 is THROW,
  ArduPlane mode 18 is QHOVER) comes from the firmware banner the log records
  (``ArduCopter V4.0.2``, ``APM:Copter V3.3``, ``ArduPlane V3.6.0``), the
  ``VER`` record's build type, or a HEARTBEAT's ``type``; names are pymavlink's
  (``mavutil.mode_mapping_bynumber``), as ArduPilot calls them.
* Motor outputs (``RCOU`` in DataFlash, ``SERVO_OUTPUT_RAW`` in telemetry) are
  PWM pulse widths [us]; the controller stream carries them as the normalised
  command ``u_i = (pwm - PWM_MIN) / (PWM_MAX - PWM_MIN)`` of motor ``i`` (the
  FL-AIR convention of the paper's gains, SPEC section 2), with the range from
  ``MOT_PWM_MIN``/``MOT_PWM_MAX`` when they are set (> 0), else ``RC3_MIN``/
  ``RC3_MAX`` (ArduCopter's fallback), else 1000-2000 us.  Which output drives
  motor ``i`` comes from ``SERVOn_FUNCTION`` (33..40 = motor 1..8) or, in logs
  older than those parameters, output ``i`` for the frame's motor count.  A
  pulse width of 0 (output disabled) becomes NaN.
* GPS time: week and milliseconds of week since 1980-01-06, minus the leap
  seconds between GPS time and UTC at that date (pymavlink always takes 18).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.log.types import FlightLog

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]

MAV_TYPE_FIXED_WING, MAV_TYPE_QUADROTOR, MAV_TYPE_HELICOPTER = 1, 2, 4
MAV_TYPE_ANTENNA_TRACKER, MAV_TYPE_GROUND_ROVER, MAV_TYPE_SUBMARINE = 5, 10, 12
MAV_TYPE_AIRSHIP = 7
BANNERS = (  # firmware banner word -> (vehicle, MAV_TYPE), as pymavlink's DFReader reads them
    ("Rover", ("ArduRover", MAV_TYPE_GROUND_ROVER)),
    ("Plane", ("ArduPlane", MAV_TYPE_FIXED_WING)),
    ("Copter", ("ArduCopter", MAV_TYPE_QUADROTOR)),
    ("Antenna", ("AntennaTracker", MAV_TYPE_ANTENNA_TRACKER)),
    ("ArduSub", ("ArduSub", MAV_TYPE_SUBMARINE)),
    ("Blimp", ("Blimp", MAV_TYPE_AIRSHIP)),
)
VER_BUILD_TYPES = {  # VER.BU (APM_BUILD_*) -> (vehicle, MAV_TYPE)
    1: ("ArduRover", MAV_TYPE_GROUND_ROVER),
    2: ("ArduCopter", MAV_TYPE_QUADROTOR),
    3: ("ArduPlane", MAV_TYPE_FIXED_WING),
    4: ("AntennaTracker", MAV_TYPE_ANTENNA_TRACKER),
    7: ("ArduSub", MAV_TYPE_SUBMARINE),
    12: ("Blimp", MAV_TYPE_AIRSHIP),
    13: ("ArduCopter", MAV_TYPE_HELICOPTER),
}
MODE_REASONS = (  # ArduPilot's ModeReason (libraries/AP_Vehicle/ModeReason.h), in order
    "UNKNOWN", "RC_COMMAND", "GCS_COMMAND", "RADIO_FAILSAFE", "BATTERY_FAILSAFE",
    "GCS_FAILSAFE", "EKF_FAILSAFE", "GPS_GLITCH", "MISSION_END", "THROTTLE_LAND_ESCAPE",
    "FENCE_BREACHED", "TERRAIN_FAILSAFE", "BRAKE_TIMEOUT", "FLIP_COMPLETE", "AVOIDANCE",
    "AVOIDANCE_RECOVERY", "THROW_COMPLETE", "TERMINATE", "TOY_MODE", "CRASH_FAILSAFE",
    "SOARING_FBW_B_WITH_MOTOR_RUNNING", "SOARING_THERMAL_DETECTED",
    "SOARING_THERMAL_ESTIMATE_DETERIORATED", "VTOL_FAILED_TRANSITION", "VTOL_FAILED_TAKEOFF",
    "FAILSAFE", "INITIALISED", "SURFACE_COMPLETE", "BAD_DEPTH", "LEAK_FAILSAFE", "SERVOTEST",
    "STARTUP", "SCRIPTING", "UNAVAILABLE", "AUTOROTATION_START", "AUTOROTATION_BAILOUT",
)  # fmt: skip
FRAME_MOTORS = {"QUAD": 4, "HEXA": 6, "OCTA": 8, "OCTAQUAD": 8, "Y6": 6, "TRI": 3, "DODECAHEXA": 12}
MOTOR_FUNCTIONS = range(33, 41)  # SERVOn_FUNCTION values of Motor1..Motor8
DEFAULT_PWM = (1000.0, 2000.0)
GPS_EPOCH_UNIX_S = 315_964_800  # 1980-01-06T00:00:00Z
LEAP_SECONDS = (  # (first unix second it applies from, GPS - UTC [s])
    (1_341_100_800, 16),  # 2012-07-01
    (1_435_708_800, 17),  # 2015-07-01
    (1_483_228_800, 18),  # 2017-01-01
)


SI_UNITS = {  # a unit label of the log (FMTU) or the dialect -> (SI unit, factor)
    "rad/s": ("rad/s", 1.0),
    "mrad/s": ("rad/s", 1e-3),
    "deg/s": ("rad/s", math.pi / 180),
    "m/s/s": ("m/s/s", 1.0),
    "mG": ("m/s/s", 9.80665e-3),  # milli standard gravity, ArduPilot's GRAVITY_MSS
    "m/s": ("m/s", 1.0),
    "cm/s": ("m/s", 1e-2),
    "m": ("m", 1.0),
    "cm": ("m", 1e-2),
    "mm": ("m", 1e-3),
    "rad": ("rad", 1.0),
    "deg": ("rad", math.pi / 180),
    "degheading": ("rad", math.pi / 180),
}


@dataclass(frozen=True)
class Vehicle:
    """The vehicle a log comes from, as far as the log says."""

    name: str = "unknown"
    mav_type: int | None = None
    source: str = "not stated in the log"

    def mode_name(self, number: int) -> str:
        """ArduPilot's name of mode ``number`` for this vehicle (``"mode 18"`` if unknown)."""
        if self.mav_type is not None:
            from pymavlink import mavutil

            names = mavutil.mode_mapping_bynumber(self.mav_type)
            if names and number in names:
                return str(names[number])
        return f"mode {number}"


def vehicle_from_texts(texts: list[str], build_type: int | None = None) -> Vehicle:
    """The vehicle named by a firmware banner among ``texts`` (or a VER build type)."""
    if build_type in VER_BUILD_TYPES:
        name, mav = VER_BUILD_TYPES[build_type]
        return Vehicle(name, mav, f"VER.BU = {build_type}")
    for text in texts:
        for word, (name, mav) in BANNERS:
            if word in text and re.search(r"V\d+\.\d+", text):
                return Vehicle(name, mav, f"firmware banner {text!r}")
    return Vehicle()


def mode_reason(code: int) -> str:
    """ArduPilot's name of a mode-change reason."""
    return MODE_REASONS[code] if 0 <= code < len(MODE_REASONS) else f"reason {code}"


def leap_seconds(unix_s: float) -> int:
    """GPS - UTC [s] at a date (16 before mid-2012 is outside the logs this reads)."""
    offset = 16
    for start, leap in LEAP_SECONDS:
        if unix_s >= start:
            offset = leap
    return offset


def gps_to_unix_ns(week: F64, ms_of_week: F64) -> F64:
    """GPS week and milliseconds of week -> UTC [ns since the Unix epoch] (float64)."""
    gps_s = GPS_EPOCH_UNIX_S + week * 604_800.0 + ms_of_week * 1e-3
    leap = np.array([leap_seconds(float(s)) for s in gps_s], dtype=np.float64)
    out: F64 = (gps_s - leap) * 1e9
    return out


def frame_motors(texts: list[str]) -> int | None:
    """Motor count from a ``Frame: QUAD`` banner (None when the log does not say)."""
    for text in texts:
        m = re.match(r"Frame:\s*([A-Z0-9]+)", text)
        if m and m.group(1) in FRAME_MOTORS:
            return FRAME_MOTORS[m.group(1)]
    return None


def pwm_range(params: Mapping[str, float]) -> tuple[float, float, str]:
    """The motors' PWM range [us] and which parameters gave it (see the module docstring)."""
    for lo, hi in (("MOT_PWM_MIN", "MOT_PWM_MAX"), ("RC3_MIN", "RC3_MAX")):
        a, b = params.get(lo, 0.0), params.get(hi, 0.0)
        if a > 0 and b > a:
            return float(a), float(b), f"{lo}/{hi}"
    return DEFAULT_PWM[0], DEFAULT_PWM[1], "default 1000-2000 us"


def motor_outputs(
    params: Mapping[str, float], n_outputs: int, motors: int | None
) -> tuple[dict[int, int], str]:
    """Motor number -> output number (1-based), and where the mapping came from."""
    functions = {
        n: int(params[f"SERVO{n}_FUNCTION"])
        for n in range(1, n_outputs + 1)
        if f"SERVO{n}_FUNCTION" in params
    }
    if functions:
        out = {f - 32: n for n, f in functions.items() if f in MOTOR_FUNCTIONS}
        return dict(sorted(out.items())), "SERVOn_FUNCTION"
    if motors is None:
        return {}, "no SERVOn_FUNCTION parameters and no frame banner"
    return {i: i for i in range(1, min(motors, n_outputs) + 1)}, f"outputs 1-{motors} (frame)"


def normalised(pwm: F64, lo: float, hi: float) -> F64:
    """``(pwm - lo) / (hi - lo)``; a 0 pulse (output off) -> NaN."""
    out: F64 = (pwm - lo) / (hi - lo)
    out[pwm == 0] = math.nan
    return out


def on_time_base(
    log: FlightLog, role: str, source: str, t_us: I64, t0_us: int, columns: dict[str, F64]
) -> pd.DataFrame:
    """A stream frame with ``t`` [s from ``t0_us``] first, subtracted in integer microseconds.

    Samples out of time order are sorted, with a warning naming how many.
    """
    frame = pd.DataFrame(columns)
    back = int(np.sum(np.diff(t_us) < 0))
    if back:
        order = np.argsort(t_us, kind="stable")
        t_us, frame = t_us[order], frame.iloc[order].reset_index(drop=True)
        log.warn(f"{role}: {back} {source} sample(s) out of time order were sorted")
    frame.insert(0, "t", (t_us - t0_us).astype(np.float64) * 1e-6)
    return frame
