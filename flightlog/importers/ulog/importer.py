"""PX4 ULog importer (pyulog), NED/FRD converted to ENU/FLU at the boundary.

Streams and the PX4 topics they come from (instance 0 unless overridden):

* ``imu`` <- ``sensor_combined``: ``gyro_rad[0..2]`` [rad/s] and
  ``accelerometer_m_s2[0..2]`` [m/s^2, specific force], body FRD -> FLU
  (y and z negated), stamped with ``timestamp`` (``accelerometer_timestamp_relative``
  is 0 in both real logs and is ignored).  ``accelerometer_clipping`` samples are
  reported.
* ``attitude`` <- ``vehicle_attitude``: ``q[0..3]`` (w, x, y, z; FRD body ->
  NED world) becomes ``q_enu_flu = Q_ENU_NED (x) q_ned_frd (x) Q_FRD_FLU``
  (:mod:`flightlog.importers.frames`).
* ``altitude`` <- ``vehicle_local_position``: ``z = -z_ned`` [m] relative to
  the EKF origin and ``z_dot = -vz``; rows with ``z_valid = 0`` are dropped.
  That is the default because it is always estimated; ``dist_bottom`` (height
  above ground from a range sensor or terrain estimate, rows with
  ``dist_bottom_valid = 0`` dropped) is chosen with
  ``--topic altitude=vehicle_local_position.dist_bottom``.
* ``pilot`` <- ``manual_control_setpoint`` (old ``x, y, z, r`` or new ``roll,
  pitch, yaw, throttle`` fields): the raw sticks are kept as ``stick_roll,
  stick_pitch, stick_yaw, throttle``, and ``q_usr`` is what a PX4 stabilised
  mode asks for: roll = ``stick_roll * tilt_max``, pitch (FRD) =
  ``-stick_pitch * tilt_max`` with ``tilt_max`` the log's ``MPC_MAN_TILT_MAX``
  (or ``MPC_MAN_R_MAX``/``_P_MAX``; 35 deg default), yaw held at the vehicle's
  yaw (last attitude sample), composed ZYX in NED/FRD and converted like the
  attitude.

``--topic ROLE=TOPIC[:INSTANCE][.FIELD]`` picks another topic (with the same
fields) for a role.  Timestamps are microseconds since boot: ``timestamp``
with ``--time-source log`` (and ``auto``), ``timestamp_sample`` (where a topic
has it) with ``--time-source header``; they are subtracted as integers (a
SITL log's boot clock is the Unix epoch, where float seconds lose 0.2 us).
A sample stamped 0 (a topic copied before it was ever published, seen in a
public PX4 log) or more than an hour before the file's own start is not a
time: it is dropped, with a warning, instead of stretching the log to 1.7e9 s.
The absolute start comes from GPS UTC time (``sensor_gps``/
``vehicle_gps_position``, fix >= 2) when the log has it.

The logged text messages (``ulog_messages``, with their log level as the code)
become :attr:`~flightlog.log.types.FlightLog.events`; every topic of the file is
listed in ``metadata.extra["topics"]`` with pyulog's count.  Logging dropouts
and a file cut inside a record are warnings; anything pyulog cannot parse is a
:class:`~flightlog.errors.LogFormatError`.
"""

from __future__ import annotations

import contextlib
import io
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.importers import ImportOptions
from flightlog.importers.frames import (
    euler_to_quat,
    frd_to_flu,
    ned_frd_to_enu_flu,
    normalize_quats,
)
from flightlog.importers.ulog.file import (
    arming_states,
    dataset,
    events,
    topic_table,
    truncated_bytes,
    utc_offset_us,
)
from flightlog.log.types import FlightLog, LogMetadata, make_stream
from flightlog.progress import progress

MAGIC = b"ULog\x01\x12\x35"
DEFAULT_TOPICS = {
    "imu": "sensor_combined",
    "attitude": "vehicle_attitude",
    "altitude": "vehicle_local_position.z",
    "pilot": "manual_control_setpoint",
}
DEFAULT_TILT_MAX_DEG = 35.0
NOT_A_TIME_US = 3600 * 10**6
"""A sample stamped this long before the file's start [us] (or 0) is an outlier."""

Data = dict[str, npt.NDArray[Any]]


def _parse(path: Path, names: list[str] | None) -> tuple[Any, list[str]]:
    """``pyulog.ULog`` of ``path`` and whatever pyulog printed (it reports on stdout)."""
    from pyulog import ULog

    out = io.StringIO()
    try:
        with path.open("rb") as fh, contextlib.redirect_stdout(out):  # closed even when it fails
            ulog = ULog(fh, message_name_filter_list=names)
    except (OSError, ValueError, IndexError, KeyError, OverflowError, struct.error) as err:
        raise LogFormatError(path, f"not a readable PX4 ULog: {err}") from err
    except Exception as err:  # pyulog raises its own ULogException and bare Exceptions
        raise LogFormatError(path, f"not a readable PX4 ULog: {err}") from err
    return ulog, [line.strip() for line in out.getvalue().splitlines() if line.strip()]


def _split_topic(spec: str) -> tuple[str, int, str]:
    """``TOPIC[:INSTANCE][.FIELD]`` -> (topic, instance, field)."""
    name, _, fld = spec.partition(".")
    name, _, inst = name.partition(":")
    return name, int(inst) if inst.isdigit() else 0, fld


def _time_key(data: Data, time_source: str) -> str:
    return (
        "timestamp_sample"
        if time_source == "header" and "timestamp_sample" in data
        else "timestamp"
    )


def _times(path: Path, data: Data, time_source: str, t0_us: int) -> npt.NDArray[np.float64]:
    """Seconds from ``t0_us`` (boot clock), subtracted in integer microseconds."""
    key = _time_key(data, time_source)
    us = data[key].astype(np.int64)
    if np.any(np.diff(us) < 0):
        i = int(np.flatnonzero(np.diff(us) < 0)[0]) + 1
        raise LogFormatError(path, f"{key} decreases at sample {i}")
    t: npt.NDArray[np.float64] = (us - t0_us).astype(np.float64) * 1e-6
    return t


def _drop_outliers(data: Data, topic: str, start_us: int, log: FlightLog) -> Data:
    """``data`` without samples whose timestamp is 0 or an hour before the file's start."""
    ts = data["timestamp"].astype(np.int64)
    bad = (ts == 0) | (ts < start_us - NOT_A_TIME_US)
    if not bad.any():
        return data
    zero = int(np.count_nonzero(ts[bad] == 0))
    what = (
        f"{zero} stamped 0"
        if zero == int(bad.sum())
        else f"{int(bad.sum())} stamped 0 or long before the start"
    )
    log.warn(f"{topic}: {what} (not a time: the topic was not yet published) ignored")
    return {k: v[~bad] for k, v in data.items()}


def _vector(path: Path, data: Data, field: str, topic: str, n: int = 3) -> npt.NDArray[np.float64]:
    keys = [f"{field}[{i}]" for i in range(n)]
    missing = [k for k in keys if k not in data]
    if missing:
        raise MissingStreamError(path, topic, f"topic has no field {missing[0]}")
    return np.column_stack([data[k].astype(np.float64) for k in keys])


def _imu(path: Path, data: Data, topic: str, log: FlightLog, ts: str, t0: int) -> pd.DataFrame:
    gyro = frd_to_flu(_vector(path, data, "gyro_rad", topic))
    acc = frd_to_flu(_vector(path, data, "accelerometer_m_s2", topic))
    clip = data.get("accelerometer_clipping")
    if clip is not None and np.count_nonzero(clip):
        log.warn(f"{topic}: accelerometer_clipping set in {np.count_nonzero(clip)} sample(s)")
    log.metadata.conversions.append(
        f"imu: {topic} gyro_rad, accelerometer_m_s2 body FRD -> FLU (y, z negated)"
    )
    return make_stream(
        _times(path, data, ts, t0),
        acc_x=acc[:, 0],
        acc_y=acc[:, 1],
        acc_z=acc[:, 2],
        gyro_x=gyro[:, 0],
        gyro_y=gyro[:, 1],
        gyro_z=gyro[:, 2],
    )


def _attitude(path: Path, data: Data, topic: str, log: FlightLog, ts: str, t0: int) -> pd.DataFrame:
    q, off = normalize_quats(_vector(path, data, "q", topic, 4))
    if off:
        log.warn(f"{topic}: {off} quaternion(s) with |q| off 1 by more than 1e-3 (normalised)")
    q = ned_frd_to_enu_flu(q)
    log.metadata.conversions.append(
        f"attitude: {topic} q (wxyz, NED <- FRD) -> ENU <- FLU as Q_ENU_NED (x) q (x) Q_FRD_FLU"
    )
    t = _times(path, data, ts, t0)
    return make_stream(t, q_w=q[:, 0], q_x=q[:, 1], q_y=q[:, 2], q_z=q[:, 3])


def _altitude(
    path: Path, data: Data, topic: str, fld: str, log: FlightLog, ts: str, t0: int
) -> pd.DataFrame:
    fld = fld or "z"
    if fld not in ("z", "dist_bottom") or fld not in data:
        raise MissingStreamError(
            path, "altitude", f"{topic} has no field {fld!r} (use z or dist_bottom)"
        )
    valid_key = "z_valid" if fld == "z" else "dist_bottom_valid"
    ok = data[valid_key].astype(bool) if valid_key in data else np.ones(len(data[fld]), bool)
    if not ok.all():
        log.warn(
            f"altitude: {np.count_nonzero(~ok)} {topic} sample(s) with {valid_key} = 0 dropped"
        )
    t = _times(path, data, ts, t0)[ok]
    raw = data[fld].astype(np.float64)[ok]
    cols = {"z": -raw if fld == "z" else raw}  # z is a NED coordinate, dist_bottom a height
    if fld == "dist_bottom" and "dist_bottom_rate" in data:
        cols["z_dot"] = data["dist_bottom_rate"].astype(np.float64)[ok]
        rate = "z_dot = dist_bottom_rate"
    elif "vz" in data:
        cols["z_dot"] = -data["vz"].astype(np.float64)[ok]
        rate = "z_dot = -vz"
    else:
        rate = "no z_dot"
    what = "z = -z (NED, EKF origin)" if fld == "z" else "z = dist_bottom (height above ground)"
    log.metadata.conversions.append(f"altitude: {topic} {what}, {rate}")
    return make_stream(t, **cols)


def _tilt_max(ulog: Any) -> tuple[float, str]:
    params = ulog.initial_parameters
    for name in ("MPC_MAN_TILT_MAX", "MPC_MAN_R_MAX", "MPC_MAN_P_MAX"):
        if name in params:
            return float(params[name]), name
    return DEFAULT_TILT_MAX_DEG, "default"


def _pilot(
    path: Path,
    data: Data,
    topic: str,
    ulog: Any,
    log: FlightLog,
    ts: str,
    attitude: Data | None,
    t0: int,
) -> pd.DataFrame:
    new = "roll" in data
    keys = ("roll", "pitch", "yaw", "throttle") if new else ("y", "x", "r", "z")
    if any(k not in data for k in keys):
        raise MissingStreamError(path, "pilot", f"{topic} has no stick fields {', '.join(keys)}")
    roll_s, pitch_s, yaw_s, thr = (data[k].astype(np.float64) for k in keys)
    t = _times(path, data, ts, t0)
    tilt_deg, source = _tilt_max(ulog)
    tilt = math.radians(tilt_deg)
    yaw = np.zeros_like(t)
    if attitude is not None:
        qa = _vector(path, attitude, "q", "vehicle_attitude", 4)
        w, x, y, z = qa.T
        yaw_a = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))  # NED yaw
        idx = np.searchsorted(_times(path, attitude, ts, t0), t, side="right") - 1
        yaw = np.where(idx >= 0, yaw_a[np.clip(idx, 0, None)], yaw_a[0])
    q_ned = euler_to_quat(np.column_stack([yaw, -pitch_s * tilt, roll_s * tilt]), "ZYX")
    q = ned_frd_to_enu_flu(q_ned)
    log.metadata.conversions.append(
        f"pilot: {topic} sticks -> q_usr: roll = stick_roll * {tilt_deg:g} deg, pitch (FRD) = "
        f"-stick_pitch * {tilt_deg:g} deg ({source}), yaw held at the vehicle's, NED/FRD -> ENU/FLU"
    )
    return make_stream(
        t,
        q_usr_w=q[:, 0],
        q_usr_x=q[:, 1],
        q_usr_y=q[:, 2],
        q_usr_z=q[:, 3],
        stick_roll=roll_s,
        stick_pitch=pitch_s,
        stick_yaw=yaw_s,
        throttle=thr,
    )


def _choose_topics(path: Path, topics: dict[str, str]) -> dict[str, str]:
    unknown = [r for r in topics if r not in DEFAULT_TOPICS]
    if unknown:
        raise MissingStreamError(
            path, unknown[0], f"not a ULog stream role (known: {', '.join(DEFAULT_TOPICS)})"
        )
    return {**DEFAULT_TOPICS, **topics}


class UlogImporter:
    """PX4 ULog files (see the module docstring for topics and conversions)."""

    name = "ulog"

    def sniff(self, path: Path) -> bool:
        """A file starting with the ULog magic ``ULog\\x01\\x12\\x35``."""
        if not path.is_file():
            return False
        with path.open("rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read ``path`` into canonical streams."""
        chosen = _choose_topics(path, dict(options.topics))
        with progress(f"reading {path.name}", total=1, enabled=options.progress) as bar:
            ulog, printed = _parse(path, None)  # every topic: info lists the whole file
            bar.advance()
        ts = "header" if options.time_source == "header" else "log"
        log = FlightLog(metadata=LogMetadata(source=str(path), format="ulog", time_source=ts))
        for line in printed:
            log.warn(f"pyulog: {line}")
        found: dict[str, Data] = {}
        for role, spec in chosen.items():
            topic, inst, _ = _split_topic(spec)
            d = dataset(ulog, topic, inst)
            if d is None and role in options.topics:
                have = sorted({f"{x.name}:{x.multi_id}" for x in ulog.data_list})
                raise MissingStreamError(
                    path, role, f"topic {spec!r} is not in the log (it has {', '.join(have)})"
                )
            if d is not None:
                d = _drop_outliers(d, f"{topic}:{inst}", int(ulog.start_timestamp), log)
            if d is not None and len(d["timestamp"]):
                found[role] = d
                log.metadata.topic_map[role] = f"{topic}:{inst}" + (
                    f".{_split_topic(spec)[2]}" if role == "altitude" else ""
                )
        firsts = [int(d[_time_key(d, ts)][0]) for d in found.values()]
        t0 = min(firsts) if firsts else int(ulog.start_timestamp)
        self._build(path, ulog, found, chosen, log, ts, t0)
        self._report(path, ulog, log, t0)
        return log

    def _build(
        self,
        path: Path,
        ulog: Any,
        found: dict[str, Data],
        chosen: dict[str, str],
        log: FlightLog,
        ts: str,
        t0: int,
    ) -> None:
        if "imu" in found:
            log.streams["imu"] = _imu(path, found["imu"], chosen["imu"], log, ts, t0)
        else:
            log.warn(f"no {chosen['imu']} topic: the log has no IMU stream")
        if "attitude" in found:
            log.streams["attitude"] = _attitude(
                path, found["attitude"], chosen["attitude"], log, ts, t0
            )
            log.metadata.extra["attitude_source"] = {
                "topic": log.metadata.topic_map["attitude"],
                "type": "PX4 estimator attitude",
                "imu_orientation": False,
                "same_sensor_as_imu": True,  # the estimator runs on the logged IMU
            }
        if "altitude" in found:
            topic, _, fld = _split_topic(chosen["altitude"])
            alt = _altitude(path, found["altitude"], topic, fld, log, ts, t0)
            if len(alt):
                log.streams["altitude"] = alt
        if "pilot" in found:
            log.streams["pilot"] = _pilot(
                path, found["pilot"], chosen["pilot"], ulog, log, ts, found.get("attitude"), t0
            )
        log.metadata.conversions.append(
            "time: PX4 microseconds since boot -> s from the first sample (integer subtraction)"
        )
        log.rebase_time()  # a no-op unless a stream was dropped after t0 was taken
        offset = utc_offset_us(ulog)
        log.metadata.start_ns = 0 if offset is None else t0 * 1000 + round(offset * 1e3)
        log.metadata.extra["boot_time_at_t0_s"] = t0 * 1e-6
        log.metadata.extra["boot_time_at_t0_us"] = t0
        log.metadata.extra["start_time_source"] = "GPS UTC" if offset is not None else "unknown"

    def _report(self, path: Path, ulog: Any, log: FlightLog, t0: int) -> None:
        info = ulog.msg_info_dict
        log.metadata.extra.update(
            {k: str(info[k]) for k in ("ver_hw", "ver_sw", "sys_name") if k in info}
        )
        log.events = events(ulog, t0)  # those logged before the first sample keep t < 0
        arming = arming_states(ulog, t0)
        if arming:
            log.metadata.extra["arming"] = arming
        log.metadata.extra["topics"] = topic_table(ulog, log, t0)
        drops = [float(d.duration) for d in ulog.dropouts]
        if drops:
            log.warn(
                f"{len(drops)} logging dropout(s), {sum(drops) / 1e3:.3f} s in total "
                f"(longest {max(drops):.0f} ms): data missing there"
            )
        if ulog.file_corruption:
            log.warn("pyulog found corrupt records and skipped them (data around them is lost)")
        cut = truncated_bytes(path)
        if cut > 0:
            log.warn(
                f"the file ends inside a record ({cut} bytes): it looks truncated; "
                f"what was logged after t = {log.duration:.3f} s is lost"
            )


IMPORTER = UlogImporter()
