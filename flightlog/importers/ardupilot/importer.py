"""ArduPilot DataFlash importer (``.bin`` and text ``.log``), recognised by content.

The format reader is :mod:`flightlog.importers.ardupilot.dataflash`; which
message feeds which stream, and the frame and unit conversions, are in
:mod:`flightlog.importers.ardupilot.streams`.  Besides the streams:

* ``FlightLog.events``: every ``MODE`` record as a ``"mode"`` event named as
  ArduPilot names the mode for the vehicle (ArduCopter 18 = ``THROW``), code
  the mode number; every ``MSG`` as a ``"message"`` event.  Mode-change
  reasons (``Rsn``: ``RC_COMMAND``, ``THROW_COMPLETE``, ...) are listed in
  ``metadata.extra["modes"]``; Throw mode's own stages (``THRO.Stage``, when
  logged) in ``extra["throw_stages"]``; ``EV`` records in ``extra["ev"]``.
* ``extra["parameters"]``: every ``PARM`` (the last value logged of each);
  ``extra["parameter_changes"]`` those logged again with another value.
* ``extra["messages_by_type"]``: the record count of every message type.
* Time: ``TimeUS`` (``TimeMS`` in old logs) since boot, subtracted in integer
  microseconds, then seconds from the first sample of any stream.  The
  absolute start comes from the GPS's week and time of week (3-D fix) when
  logged.  ``--time-source header`` has nothing else to use and is refused.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from flightlog.errors import LogFormatError, MissingStreamError
from flightlog.importers import ImportOptions
from flightlog.importers.ardupilot import streams as st
from flightlog.importers.ardupilot.common import (
    MAV_TYPE_HELICOPTER,
    MAV_TYPE_QUADROTOR,
    Vehicle,
    frame_motors,
    gps_to_unix_ns,
    mode_reason,
    on_time_base,
    vehicle_from_texts,
)
from flightlog.importers.ardupilot.dataflash import (
    DataFlash,
    is_binary_dataflash,
    is_text_dataflash,
)
from flightlog.log.types import FlightLog, LogEvent, LogMetadata
from flightlog.progress import progress

ROLES = ("imu", "attitude", "altitude", "controller")
EV_NAMES = {  # AP_Logger LogEvent ids seen in copter logs
    10: "ARMED",
    11: "DISARMED",
    15: "AUTO_ARMED",
    17: "LAND_COMPLETE_MAYBE",
    18: "LAND_COMPLETE",
    25: "SET_HOME",
    28: "NOT_LANDED",
}
THROW_STAGES = (  # ArduCopter ModeThrow stages (THRO.Stage)
    "Throw_Disarmed",
    "Throw_Detecting",
    "Throw_Wait_Throttle_Unlimited",
    "Throw_Uprighting",
    "Throw_HgtStabilise",
    "Throw_PosHold",
)
COPTER_LOG_IMU_BIT = 7  # ArduCopter LOG_BITMASK: MASK_LOG_IMU


def _texts(df: DataFlash) -> list[str]:
    return [str(m) for m in df.columns("MSG").get("Message", [])] if "MSG" in df else []


def _params(df: DataFlash) -> tuple[dict[str, float], list[dict[str, Any]]]:
    """Last logged value of each parameter, and the ones logged again with another value."""
    if "PARM" not in df:
        return {}, []
    cols = df.columns("PARM")
    names, values = cols["Name"], np.asarray(cols["Value"], dtype=np.float64)
    t = df.time_us("PARM")
    params: dict[str, float] = {}
    changes: list[dict[str, Any]] = []
    for name, value, tu in zip(names, values, t, strict=True):
        v = float(value)
        if name in params and params[name] != v:
            changes.append({"t_boot_s": int(tu) * 1e-6, "name": str(name), "value": v})
        params[str(name)] = v
    return params, changes


def _vehicle(df: DataFlash, texts: list[str]) -> Vehicle:
    build = None
    if "VER" in df and "BU" in df.formats["VER"].columns and df.counts["VER"]:
        build = int(np.asarray(df.columns("VER")["BU"])[0])
    return vehicle_from_texts(texts, build)


def _start_ns(df: DataFlash) -> tuple[int | None, str]:
    """UTC [ns] at boot time 0 from GPS fixes (Status >= 3), or None."""
    if "GPS" not in df:
        return None, "unknown (no GPS records)"
    c = df.columns("GPS")
    week_col, tow_col = ("GWk", "GMS") if "GWk" in c else ("Week", "TimeMS")
    if week_col not in c or "Status" not in c:
        return None, "unknown (GPS records without week and time of week)"
    week = np.asarray(c[week_col], dtype=np.float64)
    tow = np.asarray(c[tow_col], dtype=np.float64)
    ok = (np.asarray(c["Status"]) >= 3) & (week > 0)
    if "I" in c:
        ok &= np.asarray(c["I"]) == 0
    if not ok.any():
        return None, "unknown (no GPS 3-D fix with GPS time)"
    boot_ns = df.time_us("GPS")[ok].astype(np.float64) * 1e3
    utc = gps_to_unix_ns(week[ok], tow[ok])
    return int(np.median(utc - boot_ns)), "GPS week and time of week (3-D fix)"


def _events(df: DataFlash, vehicle: Vehicle) -> tuple[list[tuple[int, int, LogEvent]], list[Any]]:
    """(boot us, file position, event) for MODE and MSG; and the mode list with reasons."""
    out: list[tuple[int, int, LogEvent]] = []
    modes: list[dict[str, Any]] = []
    if "MODE" in df:
        c = df.columns("MODE")
        nums = np.asarray(c["ModeNum"] if "ModeNum" in c else c["Mode"]).astype(np.int64)
        reasons = c.get("Rsn")
        for i, (tu, seq, num) in enumerate(
            zip(df.time_us("MODE"), df.sequence("MODE"), nums, strict=True)
        ):
            name = vehicle.mode_name(int(num))
            out.append((int(tu), int(seq), LogEvent(0.0, "mode", name, int(num))))
            entry: dict[str, Any] = {"t_boot_s": int(tu) * 1e-6, "mode": name, "number": int(num)}
            if reasons is not None:
                entry["reason"] = mode_reason(int(reasons[i]))
            modes.append(entry)
    if "MSG" in df:
        for tu, seq, text in zip(
            df.time_us("MSG"), df.sequence("MSG"), df.columns("MSG")["Message"], strict=True
        ):
            out.append((int(tu), int(seq), LogEvent(0.0, "message", str(text))))
    out.sort(key=lambda e: (e[0], e[1]))
    return out, modes


def _changes(
    df: DataFlash, name: str, col: str, names: tuple[str, ...] | dict[int, str]
) -> list[Any]:
    """Boot times and names of the records of ``name`` where ``col`` changes value."""
    if name not in df or col not in df.formats[name].columns:
        return []
    v = np.asarray(df.columns(name)[col]).astype(np.int64)
    t = df.time_us(name)
    keep = np.ones(len(v), dtype=bool) if name == "EV" else np.r_[True, v[1:] != v[:-1]]
    out = []
    for tu, x in zip(t[keep], v[keep], strict=True):
        label = (
            names.get(int(x))
            if isinstance(names, dict)
            else (names[x] if 0 <= x < len(names) else None)
        )
        out.append(
            {"t_boot_s": int(tu) * 1e-6, col.lower(): int(x), "name": label or f"{name} {x}"}
        )
    return out


def _on_clock(entry: dict[str, Any], t0: float) -> dict[str, Any]:
    """``entry`` with its boot time replaced by ``t`` on the log's clock, first."""
    rest = {k: v for k, v in entry.items() if k != "t_boot_s"}
    return {"t": entry["t_boot_s"] - t0, **rest}


def open_dataflash(path: Path) -> DataFlash:
    """The binary or text reader for ``path`` (each a :class:`DataFlash`)."""
    if is_binary_dataflash(path):
        from flightlog.importers.ardupilot.dataflash_bin import BinaryDataFlash

        return BinaryDataFlash(path)
    from flightlog.importers.ardupilot.dataflash_text import TextDataFlash

    return TextDataFlash(path)


class DataFlashImporter:
    """ArduPilot DataFlash logs (see the module docstring)."""

    name = "dataflash"

    def sniff(self, path: Path) -> bool:
        """A file starting with a FMT record, or a text log with a ``FMT, ...BBnNZ`` line."""
        if not path.is_file():
            return False
        return is_binary_dataflash(path) or is_text_dataflash(path)

    def read(self, path: Path, options: ImportOptions) -> FlightLog:
        """Read ``path`` into canonical streams, events and metadata."""
        if options.time_source not in ("auto", "log"):
            raise LogFormatError(
                path,
                "a DataFlash log has one clock (TimeUS since boot); "
                "use --time-source log (or auto, the default)",
            )
        if options.mapping is not None:
            raise LogFormatError(
                path, "a --mapping file is for CSVs and bags; name DataFlash sources with --topic"
            )
        unknown = [r for r in options.topics if r not in ROLES]
        if unknown:
            raise MissingStreamError(
                path, unknown[0], f"not a DataFlash stream role (known: {', '.join(ROLES)})"
            )
        with progress(f"reading {path.name}", total=1, enabled=options.progress) as bar:
            df = open_dataflash(path)
            bar.advance()
        if not df.timed_types():
            raise LogFormatError(
                path, "no record has a TimeUS or TimeMS clock (an APM 2-era log?): cannot time it"
            )
        fmt = "dataflash" if is_binary_dataflash(path) else "dataflash-text"
        log = FlightLog(metadata=LogMetadata(source=str(path), format=fmt, time_source="log"))
        for w in df.warnings:
            log.warn(w)
        texts = _texts(df)
        params, changes = _params(df)
        vehicle = _vehicle(df, texts)
        picked = self._streams(df, params, vehicle, texts, dict(options.topics), log)
        self._assemble(df, log, picked)
        self._describe(df, log, params, changes, vehicle, texts)
        return log

    def _streams(
        self,
        df: DataFlash,
        params: Mapping[str, float],
        vehicle: Vehicle,
        texts: list[str],
        topics: dict[str, str],
        log: FlightLog,
    ) -> dict[str, st.Picked]:
        """The source of each role: ``--topic``, else the first candidate that can give it."""
        out: dict[str, st.Picked] = {}
        extra = log.metadata.extra
        imus = st.imu_sources(df)
        extra["imu_instances"] = {s.label: int(st.rows(df, s).sum()) for s in imus}
        for role in ("imu", "attitude", "altitude"):
            if role in topics:
                src, fld = self._override(df, role, topics[role])
                out[role] = self._build(df, role, src, fld)
                extra[f"{role}_choice"] = f"{out[role].source} (--topic)"
                continue
            cands = self._candidates(df, role, params, imus)
            for i, (src, fld, why) in enumerate(cands):
                try:
                    out[role] = self._build(df, role, src, fld)
                except MissingStreamError as err:
                    log.warn(f"{role}: {src.label} cannot be used: {err.reason}")
                    continue
                extra[f"{role}_choice"] = f"{out[role].source}: {why}"
                others = [s.label for s, _, _ in cands if s != src]
                log.metadata.conversions.append(
                    f"{role}: {out[role].source} chosen ({why})"
                    + (f"; also logged: {', '.join(others)}" if others and i == 0 else "")
                )
                break
        ekf, core = st.primary_core(df, params)
        switches = st.lane_switches(df, ekf)
        if switches:
            log.warn(
                f"the primary EKF core changed {switches} time(s) during the log (lane "
                f"switches); imu and attitude follow core {core}, the primary most of the time"
            )
        if "imu" not in out:
            why = self._no_imu(params, vehicle) if not imus else "no usable IMU records"
            log.warn(why)
            extra["missing_streams"] = {"imu": why}
        if topics.get("controller", "RCOU") != "RCOU":
            raise MissingStreamError(df.path, "controller", "only RCOU can give it")
        try:
            ctl = st.controller(df, params, frame_motors(texts) or self._motors(vehicle))
        except MissingStreamError as err:
            log.warn(f"controller: RCOU cannot be used: {err.reason}")
            ctl = None
        if ctl is not None:
            out["controller"] = ctl
        return out

    @staticmethod
    def _candidates(
        df: DataFlash, role: str, params: Mapping[str, float], imus: list[st.Source]
    ) -> list[tuple[st.Source, str, str]]:
        """(source, field, why) in order of preference (see :mod:`.streams`)."""
        if role == "imu":
            if not imus:
                return []
            first, why = st.choose_imu(df, params, imus)
            rest = [(s, "", "the next IMU: the preferred one cannot be used") for s in imus]
            return [(first, "", why), *[r for r in rest if r[0] != first]]
        if role == "attitude":
            return [(s, "", why) for s, why in st.attitude_sources(df, params)]
        order = "the first of CTUN.Alt, BARO.Alt, RFND.Dist in the log"
        return [(s, fld, order) for s, fld in st.altitude_sources(df)]

    @staticmethod
    def _build(df: DataFlash, role: str, src: st.Source, fld: str) -> st.Picked:
        if role == "imu":
            return st.imu(df, src)
        if role == "attitude":
            return st.attitude(df, src)
        return st.altitude(df, src, fld or "Alt")

    @staticmethod
    def _motors(vehicle: Vehicle) -> int | None:
        return 4 if vehicle.mav_type in (MAV_TYPE_QUADROTOR, MAV_TYPE_HELICOPTER) else None

    @staticmethod
    def _no_imu(params: Mapping[str, float], vehicle: Vehicle) -> str:
        msg = "no IMU records (IMU, IMU2, IMU3): the log has no IMU stream"
        mask = params.get("LOG_BITMASK")
        if (
            mask is not None
            and vehicle.name == "ArduCopter"
            and not int(mask) >> COPTER_LOG_IMU_BIT & 1
        ):
            msg += (
                f"; its LOG_BITMASK = {int(mask)} leaves IMU logging off "
                f"(bit {COPTER_LOG_IMU_BIT}, value {1 << COPTER_LOG_IMU_BIT})"
            )
        return msg

    @staticmethod
    def _override(df: DataFlash, role: str, spec: str) -> tuple[st.Source, str]:
        try:
            src, fld = st.parse_source(spec)
        except ValueError as err:
            raise MissingStreamError(df.path, role, str(err)) from err
        have = st.instances(df, src.name)
        if src.instance is None and have and have[0].instance is not None:
            src = have[0]
        if src not in have:
            names = ", ".join(s.label for n in sorted(df.counts) for s in st.instances(df, n)[:8])
            raise MissingStreamError(df.path, role, f"{spec!r} is not in the log (it has {names})")
        return src, fld

    def _assemble(self, df: DataFlash, log: FlightLog, picked: dict[str, st.Picked]) -> None:
        """Streams on one time base (integer us subtracted first), events on the same clock."""
        md = log.metadata
        nonempty = {r: p for r, p in picked.items() if len(p.t_us)}
        t0 = min((int(p.t_us.min()) for p in nonempty.values()), default=None)
        if t0 is None:
            timed = [int(df.time_us(n).min()) for n in df.timed_types()]
            t0 = min(timed)
        for role, p in nonempty.items():
            log.streams[role] = on_time_base(log, role, p.source, p.t_us, t0, p.columns)
            md.topic_map[role] = p.source
            md.conversions.extend(p.conversions)
            for w in p.warnings:
                log.warn(w)
        names = {re.split(r"[\[.]", p.source)[0] for p in picked.values()} or set(df.timed_types())
        clocks = sorted({df.clock_column(n) or "" for n in names} - {""})
        md.conversions.insert(
            0, f"t = {'/'.join(clocks)} (time since boot) -> s from the first sample"
        )
        md.extra["boot_time_at_t0_s"] = t0 * 1e-6
        offset, how = _start_ns(df)
        md.start_ns = 0 if offset is None else int(offset + t0 * 1000)
        md.extra["start_time_source"] = how

    def _describe(
        self,
        df: DataFlash,
        log: FlightLog,
        params: dict[str, float],
        changes: list[Any],
        vehicle: Vehicle,
        texts: list[str],
    ) -> None:
        extra = log.metadata.extra
        t0 = float(extra["boot_time_at_t0_s"])
        events, modes = _events(df, vehicle)
        log.events = [LogEvent(tu * 1e-6 - t0, e.kind, e.text, e.code) for tu, _, e in events]
        modes = [_on_clock(m, t0) for m in modes]
        extra.update(
            vehicle=vehicle.name,
            vehicle_source=vehicle.source,
            firmware=next((x for x in texts if re.search(r"V\d+\.\d+", x)), None),
            modes=modes,
            parameters=params,
            parameter_changes=[_on_clock(c, t0) for c in changes],
            messages_by_type=dict(sorted(df.counts.items())),
        )
        for key, name, col, names in (
            ("throw_stages", "THRO", "Stage", THROW_STAGES),
            ("ev", "EV", "Id", EV_NAMES),
        ):
            rows = _changes(df, name, col, names)
            if rows:
                extra[key] = [_on_clock(r, t0) for r in rows]


IMPORTER = DataFlashImporter()
