"""MAVLink telemetry logs (``.tlog``): what a ground station recorded, read with pymavlink.

A tlog is a sequence of (8-byte big-endian receive time [us since the Unix
epoch], MAVLink 1 or 2 packet).  pymavlink reads it
(:mod:`flightlog.importers.ardupilot.tlog_scan`); flightlog keeps the messages of the
vehicle (the system and component whose HEARTBEAT is an autopilot's).

* ``imu`` <- ``HIGHRES_IMU`` (SI floats), else ``RAW_IMU`` (ArduPilot sends
  it scaled like ``SCALED_IMU``, in the dialect's units mG and mrad/s; from
  another autopilot it is raw ADC counts and is not used), else
  ``SCALED_IMU``, ``SCALED_IMU2``, ``SCALED_IMU3``.  Units come from the
  dialect's field units (1 mG = 9.80665e-3 m/s^2); body FRD -> FLU.
* ``attitude`` <- ``ATTITUDE_QUATERNION`` (wxyz), else ``ATTITUDE`` (roll,
  pitch, yaw [rad], ZYX Euler); NED/FRD -> ENU/FLU.
* ``altitude`` <- ``GLOBAL_POSITION_INT.relative_alt`` [mm above home] with
  ``z_dot = -vz`` [cm/s, NED], else ``VFR_HUD.alt`` [m] with ``climb``.
* ``controller`` <- ``SERVO_OUTPUT_RAW`` (port 0): motor commands ``u_1..u_n``
  (:mod:`flightlog.importers.ardupilot.common`), with parameters from
  ``PARAM_VALUE``.
* ``FlightLog.events``: the vehicle's HEARTBEAT mode changes, named by pymavlink
  for the HEARTBEAT's vehicle type (``cuav_flight.tlog`` is a plane: its mode 5
  is FBWA, not LOITER), and every ``STATUSTEXT`` (code = severity).

Time: ``--time-source log`` (default) is the tlog's receive time, the clock
pymavlink gives; ``header`` is the vehicle's own clock (``time_boot_ms``/
``time_usec``) put on the receive clock by one median offset per boot, the same
for every stream, so the streams keep the vehicle's own spacing.  When
the receive times misrepresent the vehicle's clock (bursts, or a log recorded
at another speed) a warning says so.  ``BAD_DATA`` packets are counted and
reported; a record whose receive time is more than a day from the log's median
(a corrupt timestamp) is ignored, with a warning.  Where the vehicle sends its
GPS time (``SYSTEM_TIME.time_unix_usec``), the first IMU sample's UTC by it is
kept in ``extra["gps_time_of_first_imu_sample"]``, and a receive clock more than
a minute from it is warned about (``cuav_flight.tlog`` was recorded 67 days after
its flight, at 4.63x).
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import numpy.typing as npt

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.importers import ImportOptions
from flightlog.importers.ardupilot import tlog_scan as ms
from flightlog.importers.ardupilot.common import (
    MAV_TYPE_HELICOPTER,
    MAV_TYPE_QUADROTOR,
    SI_UNITS,
    Vehicle,
    frame_motors,
    motor_outputs,
    normalised,
    on_time_base,
    pwm_range,
)
from flightlog.importers.frames import (
    euler_to_quat,
    frd_to_flu,
    ned_frd_to_enu_flu,
    normalize_quats,
)
from flightlog.log.types import FlightLog, LogEvent, LogMetadata
from flightlog.progress import progress

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
CANDIDATES: dict[str, tuple[str, ...]] = {
    "imu": ("HIGHRES_IMU", "RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3"),
    "attitude": ("ATTITUDE_QUATERNION", "ATTITUDE"),
    "altitude": ("GLOBAL_POSITION_INT", "VFR_HUD"),
    "controller": ("SERVO_OUTPUT_RAW",),
}
WANTED = {t for kinds in CANDIDATES.values() for t in kinds} | {
    "HEARTBEAT",
    "STATUSTEXT",
    "PARAM_VALUE",
    "SYSTEM_TIME",
}
CORRUPT_S = 86_400.0
"""A receive time further than this from the log's median [s] is a corrupt timestamp."""
ISO = "%Y-%m-%d %H:%M:%S UTC"
GPS_AGREE_S = 60.0
"""The receive clock further than this from the vehicle's GPS time [s] is warned about."""
TIME_MIN_US, TIME_MAX_US = 946_684_800 * 10**6, 4_102_444_800 * 10**6  # 2000 .. 2100


@dataclass
class _Stream:
    source: str
    rows: ms.Rows
    columns: dict[str, F64]
    conversion: str


def _si(path: Path, r: ms.Rows, msgtype: str, names: list[str], want: str) -> tuple[F64, str]:
    """Fields ``names`` of every record, in SI unit ``want``; and the dialect's unit."""
    unit = ms.field_units(msgtype).get(names[0], "")
    dim, factor = SI_UNITS.get(unit, ("", 1.0))
    if dim != want:
        raise MissingStreamError(path, msgtype, f"{msgtype}.{names[0]} is in {unit!r}, not {want}")
    cols = np.array([[float(f[n]) for n in names] for f in r.fields], dtype=np.float64)
    return cols.reshape(-1, len(names)) * factor, unit


def _imu(path: Path, kind: str, r: ms.Rows, autopilot: int) -> _Stream | None:
    if kind == "RAW_IMU" and autopilot != ms.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return None  # raw ADC counts outside ArduPilot: no scale known
    acc, au = _si(path, r, kind, ["xacc", "yacc", "zacc"], "m/s/s")
    gyro, gu = _si(path, r, kind, ["xgyro", "ygyro", "zgyro"], "rad/s")
    acc, gyro = frd_to_flu(acc), frd_to_flu(gyro)
    cols = {f"acc_{k}": acc[:, i] for i, k in enumerate("xyz")}
    cols.update({f"gyro_{k}": gyro[:, i] for i, k in enumerate("xyz")})
    conv = f"imu: {kind} x/y/zacc [{au}], x/y/zgyro [{gu}] (dialect units) -> SI, body FRD -> FLU"
    return _Stream(kind, r, cols, conv)


def _attitude(path: Path, kind: str, r: ms.Rows) -> _Stream:
    if kind == "ATTITUDE_QUATERNION":
        raw = np.array([[f[k] for k in ("q1", "q2", "q3", "q4")] for f in r.fields], np.float64)
        q, _ = normalize_quats(raw.reshape(-1, 4))
        how = "ATTITUDE_QUATERNION q1..q4 (wxyz, NED <- FRD)"
    else:
        ang, _ = _si(path, r, kind, ["yaw", "pitch", "roll"], "rad")
        q = euler_to_quat(ang, "ZYX")
        how = "ATTITUDE yaw, pitch, roll [rad], ZYX Euler of FRD in NED -> quaternion"
    q = ned_frd_to_enu_flu(q)
    conv = f"attitude: {how} -> ENU <- FLU as Q_ENU_NED (x) q (x) Q_FRD_FLU"
    return _Stream(kind, r, {f"q_{k}": q[:, i] for i, k in enumerate("wxyz")}, conv)


def _altitude(path: Path, kind: str, r: ms.Rows) -> _Stream:
    if kind == "GLOBAL_POSITION_INT":
        z, zu = _si(path, r, kind, ["relative_alt"], "m")
        vz, vu = _si(path, r, kind, ["vz"], "m/s")
        conv = (
            f"altitude: z = GLOBAL_POSITION_INT.relative_alt [{zu}] above home, "
            f"z_dot = -vz [{vu}, NED]"
        )
        return _Stream(f"{kind}.relative_alt", r, {"z": z[:, 0], "z_dot": -vz[:, 0]}, conv)
    z, zu = _si(path, r, kind, ["alt"], "m")
    climb, cu = _si(path, r, kind, ["climb"], "m/s")
    conv = f"altitude: z = VFR_HUD.alt [{zu}] (AMSL on some firmware), z_dot = climb [{cu}]"
    return _Stream(f"{kind}.alt", r, {"z": z[:, 0], "z_dot": climb[:, 0]}, conv)


def _controller(
    r: ms.Rows, params: dict[str, float], texts: list[str], vehicle: Vehicle
) -> _Stream | None:
    sub = r.keep([i for i, f in enumerate(r.fields) if int(f.get("port", 0)) == 0])
    if not sub.fields:
        return None
    n = sum(1 for k in sub.fields[0] if k.startswith("servo") and k.endswith("_raw"))
    copter = vehicle.mav_type in (MAV_TYPE_QUADROTOR, MAV_TYPE_HELICOPTER)
    mapping, how = motor_outputs(params, n, frame_motors(texts) or (4 if copter else None))
    if not mapping:
        return None
    lo, hi, rng = pwm_range(params)
    cols = {
        f"u_{m}": normalised(np.array([float(f[f"servo{o}_raw"]) for f in sub.fields]), lo, hi)
        for m, o in mapping.items()
    }
    outs = ", ".join(f"u_{m} <- servo{o}_raw" for m, o in mapping.items())
    conv = (
        f"controller: SERVO_OUTPUT_RAW PWM [us] -> u_i = (pwm - {lo:g}) / ({hi:g} - {lo:g}) "
        f"({rng}); {outs} ({how}); a 0 pulse -> NaN"
    )
    return _Stream("SERVO_OUTPUT_RAW", sub, cols, conv)


class TlogImporter:
    """MAVLink telemetry logs (see the module docstring)."""

    name = "tlog"

    def sniff(self, path: Path) -> bool:
        """A file starting with a plausible receive time (2000-2100) and a MAVLink start byte."""
        if not path.is_file():
            return False
        with path.open("rb") as fh:
            head = fh.read(9)
        if len(head) < 9 or head[8] not in (0xFE, 0xFD):
            return False
        stamp: int = struct.unpack(">Q", head[:8])[0]
        return TIME_MIN_US <= stamp <= TIME_MAX_US

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read ``path`` into canonical streams, events and metadata."""
        if options.time_source not in ("auto", "log", "header"):
            raise LogFormatError(
                path,
                f"time source must be 'auto', 'log' or 'header', not {options.time_source!r}",
            )
        ts = "log" if options.time_source == "auto" else options.time_source  # one receive clock
        if options.mapping is not None:
            raise LogFormatError(
                path, "a --mapping file is for CSVs and bags; name tlog messages with --topic"
            )
        for role in options.topics:
            if role not in CANDIDATES:
                raise MissingStreamError(
                    path, role, f"not a tlog stream role (known: {', '.join(CANDIDATES)})"
                )
        with progress(f"reading {path.name}", total=1, enabled=options.progress) as bar:
            found = ms.scan(path, WANTED)
            bar.advance()
        if not found.counts:
            raise LogFormatError(path, "no MAVLink message could be read")
        md = LogMetadata(source=str(path), format="tlog", time_source=ts)
        log = FlightLog(metadata=md)
        median_s = self._time_check(log, found.times)
        who, vehicle, autopilot = ms.vehicle_of(found.rows)
        if who is None:
            total, bad = sum(found.counts.values()), found.counts.get("BAD_DATA", 0)
            raise MissingStreamError(
                path,
                "imu",
                f"no autopilot HEARTBEAT among {total} messages ({bad} of them BAD_DATA): "
                "cannot tell which system is the vehicle",
            )
        if found.cut_bytes:
            log.warn(
                f"the file ends inside a MAVLink packet ({found.cut_bytes} bytes): it looks "
                "truncated; that last packet is lost"
            )
        mine = {k[2]: self._good(r, median_s) for k, r in found.rows.items() if k[:2] == who}
        params = {
            str(f["param_id"]): float(f["param_value"])
            for f in mine.get("PARAM_VALUE", ms.Rows()).fields
        }
        texts = [str(f["text"]) for f in mine.get("STATUSTEXT", ms.Rows()).fields]
        picked = self._pick(path, mine, autopilot, dict(options.topics))
        if "SERVO_OUTPUT_RAW" in mine:
            ctl = _controller(mine["SERVO_OUTPUT_RAW"], params, texts, vehicle)
            if ctl is not None:
                picked["controller"] = ctl
        t0, place = self._assemble(log, picked, ts)
        events = ms.mode_events(mine.get("HEARTBEAT", ms.Rows()))
        events += ms.text_events(mine.get("STATUSTEXT", ms.Rows()))
        events.sort(key=lambda e: e[0])
        at = place(np.array([tu for tu, _ in events], dtype=np.int64))
        log.events = sorted(  # placed on the vehicle's clock, the order can change by a jitter
            (
                LogEvent((int(tu) - t0) * 1e-6, e.kind, e.text, e.code)
                for tu, (_, e) in zip(at, events, strict=True)
            ),
            key=lambda e: e.t,
        )
        if "imu" in picked and "SYSTEM_TIME" in mine:
            self._gps_check(log, picked["imu"].rows, mine["SYSTEM_TIME"])
        bad = found.counts.get("BAD_DATA", 0)
        if bad:
            log.warn(
                f"{bad} BAD_DATA packet(s) (bytes pymavlink could not read as a message: "
                "bad CRC, unknown message or junk) were skipped"
            )
        md.extra.update(
            vehicle=vehicle.name,
            vehicle_source=vehicle.source,
            vehicle_system={"sysid": who[0], "compid": who[1]},
            parameters=params,
            messages_by_type=dict(sorted(found.counts.items())),
            bad_data_packets=bad,
            pymavlink_notes=found.notes[:20],
        )
        return log

    @staticmethod
    def _gps_check(log: FlightLog, imu: ms.Rows, st: ms.Rows) -> None:
        """The first IMU sample's UTC by the vehicle's GPS; a warning when the receive clock
        is more than :data:`GPS_AGREE_S` from it (a tlog recorded from a replay)."""
        boot = ms.boot_us(imu)
        off = ms.gps_offset_us(st, imu.log_us[0]) if boot is not None else None
        if boot is None or off is None:
            return
        gps_us, recv_us = int(boot[0]) + off, imu.log_us[0]
        gps = datetime.fromtimestamp(gps_us * 1e-6, tz=UTC).strftime(ISO)
        log.metadata.extra["gps_time_of_first_imu_sample"] = gps
        lead = (recv_us - gps_us) * 1e-6
        if abs(lead) > GPS_AGREE_S:
            by = f"{abs(lead) / 86_400:.1f} days" if abs(lead) > 86_400 else f"{abs(lead):.0f} s"
            recv = datetime.fromtimestamp(recv_us * 1e-6, tz=UTC).strftime(ISO)
            log.warn(
                f"the vehicle's GPS time (SYSTEM_TIME) puts the first IMU sample at {gps}, "
                f"{by} {'before' if lead > 0 else 'after'} the tlog's receive clock ({recv}): "
                "recorded later, from a replay?  Absolute times here are the receive clock's"
            )

    @staticmethod
    def _time_check(log: FlightLog, times: F64) -> float:
        """The median receive time [s]; warns about corrupt ones (> a day from it)."""
        med = float(np.median(times)) if len(times) else 0.0
        bad = np.flatnonzero(np.abs(times - med) > CORRUPT_S)
        if len(bad):
            log.warn(
                f"{len(bad)} record(s) with a corrupt tlog timestamp ignored (record "
                f"{int(bad[0])}: {times[bad[0]]:.4g} s; the log's median is {med:.0f} s)"
            )
        return med

    @staticmethod
    def _good(r: ms.Rows, median_s: float) -> ms.Rows:
        """``r`` without the records whose receive time is corrupt."""
        keep = [i for i, t in enumerate(r.log_us) if abs(t * 1e-6 - median_s) <= CORRUPT_S]
        return r if len(keep) == len(r.log_us) else r.keep(keep)

    def _pick(
        self, path: Path, mine: dict[str, ms.Rows], autopilot: int, topics: dict[str, str]
    ) -> dict[str, _Stream]:
        makers: dict[str, Callable[[str, ms.Rows], _Stream | None]] = {
            "imu": lambda k, r: _imu(path, k, r, autopilot),
            "attitude": lambda k, r: _attitude(path, k, r),
            "altitude": lambda k, r: _altitude(path, k, r),
        }
        out: dict[str, _Stream] = {}
        for role, make in makers.items():
            kinds = CANDIDATES[role]
            if role in topics:
                want = topics[role].split(".")[0]
                if want not in kinds:
                    raise MissingStreamError(
                        path, role, f"{want!r} cannot give it (use one of {', '.join(kinds)})"
                    )
                if not mine.get(want, ms.Rows()).fields:
                    have = ", ".join(k for k in kinds if mine.get(k, ms.Rows()).fields) or "none"
                    raise MissingStreamError(
                        path, role, f"the vehicle sent no {want} (it sent: {have})"
                    )
                kinds = (want,)
            for kind in kinds:
                r = mine.get(kind)
                stream = make(kind, r) if r is not None and r.fields else None
                if stream is not None:
                    out[role] = stream
                    break
        return out

    @staticmethod
    def _assemble(
        log: FlightLog, picked: dict[str, _Stream], time_source: str
    ) -> tuple[int, Callable[[I64], I64]]:
        """Streams on one time base; returns t = 0 [us since the epoch] and the event clock.

        The event clock takes a receive time [us] to the streams' time base: itself on
        the receive clock; with ``header``, interpolated between the records that carry
        the vehicle's clock (HEARTBEAT and STATUSTEXT have none of their own).
        """
        md = log.metadata
        times: dict[str, I64] = {}
        clocks: dict[str, tuple[I64, I64]] = {}
        for role, s in picked.items():
            log_us = np.asarray(s.rows.log_us, dtype=np.int64)
            boot = ms.boot_us(s.rows)
            times[role] = log_us
            if time_source == "header" and boot is None:
                log.warn(f"{role}: {s.source} has no time field of its own; receive time used")
            elif time_source == "header" and boot is not None:
                clocks[role] = (boot, log_us)
            note = ms.clock_note(boot, log_us) if time_source == "log" and role == "imu" else ""
            if note:
                log.warn(f"imu: {s.source} {note}")
        placed = ms.on_receive_clock(clocks)
        times.update(placed)
        if not times:
            raise MissingStreamError(
                md.source, "imu", "the vehicle sent no IMU, attitude or altitude message"
            )
        t0 = min(int(t.min()) for t in times.values())
        for role, s in picked.items():
            log.streams[role] = on_time_base(log, role, s.source, times[role], t0, s.columns)
            md.topic_map[role] = s.source
            md.conversions.append(s.conversion)
        clock = (
            "the vehicle's time_boot_ms/time_usec on the receive clock "
            "(one median offset per boot for every stream)"
            if time_source == "header"
            else "the tlog's receive time"
        )
        md.conversions.insert(0, f"t = {clock}, s from the first sample")
        md.start_ns = t0 * 1000
        md.extra["start_time_source"] = "tlog receive time (the ground station's clock)"
        return t0, ms.receive_to_placed(clocks, placed)


IMPORTER = TlogImporter()
