"""Reading a tlog through pymavlink: message counts, the vehicle's messages, clocks and events.

The importer is :mod:`flightlog.importers.ardupilot.tlog`.  Here: one pass of
pymavlink's ``mavlogfile`` over the file (the MAVLink 2 parser of the
``ardupilotmega`` dialect, which reads MAVLink 1 packets too), keeping the
fields of the message types flightlog uses per sending (system, component);
which of those is the vehicle; the vehicle's clock against the receive clock;
and HEARTBEAT mode changes and STATUSTEXT lines as log events.
"""

from __future__ import annotations

import contextlib
import io
import struct
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.errors import LogFormatError
from flightlog.importers.ardupilot.common import Vehicle
from flightlog.log.types import LogEvent

I64 = npt.NDArray[np.int64]
MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_INVALID, MAV_TYPE_GCS = 3, 8, 6
REBOOT_US = 1_000_000
"""The vehicle's clock falling back by more than this [us] is a reboot."""
STATUSTEXT_CHUNK = 50
"""Characters in one STATUSTEXT; a MAVLink 2 text split into chunks ends with a shorter one."""


@dataclass
class Rows:
    """The records of one message type from one sender: receive time [us] and fields."""

    log_us: list[int] = field(default_factory=list)
    fields: list[dict[str, Any]] = field(default_factory=list)

    def keep(self, which: list[int]) -> Rows:
        """The records at positions ``which``."""
        return Rows([self.log_us[i] for i in which], [self.fields[i] for i in which])


@dataclass
class Scan:
    """What one pass over a tlog found.

    Attributes
    ----------
    counts : messages per type, as pymavlink's ``recv_msg`` loop yields them (``BAD_DATA`` too).
    rows : (system, component, type) -> records, for the types asked for.
    times : receive time [s] of every message, in file order.
    notes : whatever pymavlink printed.
    cut_bytes : bytes of a last packet the file ends inside (0: it ends cleanly).
    """

    counts: Counter[str]
    rows: dict[tuple[int, int, str], Rows]
    times: npt.NDArray[np.float64]
    notes: list[str]
    cut_bytes: int = 0


def dialect() -> Any:
    """pymavlink's MAVLink 2 ``ardupilotmega`` dialect module."""
    from pymavlink.dialects.v20 import ardupilotmega

    return ardupilotmega


def field_units(msgtype: str) -> dict[str, str]:
    """The dialect's unit of every field of ``msgtype`` (``{"xacc": "mG", ...}``)."""
    cls = getattr(dialect(), f"MAVLink_{msgtype.lower()}_message")
    units: dict[str, str] = cls.fieldunits_by_name
    return units


def scan(path: Path, wanted: set[str]) -> Scan:
    """Every message of ``path`` through pymavlink; the fields of the ``wanted`` types."""
    from pymavlink import mavutil

    counts: Counter[str] = Counter()
    rows: dict[tuple[int, int, str], Rows] = {}
    times: list[float] = []
    printed = io.StringIO()
    saved = mavutil.mavlink
    mavutil.mavlink = dialect()  # the MAVLink 2 parser for this file, not a global switch
    try:
        with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
            conn = mavutil.mavlogfile(str(path), robust_parsing=True)
            try:
                while (m := conn.recv_msg()) is not None:
                    kind = m.get_type()
                    counts[kind] += 1
                    times.append(m._timestamp)
                    if kind in wanted:
                        r = rows.setdefault((m.get_srcSystem(), m.get_srcComponent(), kind), Rows())
                        r.log_us.append(round(m._timestamp * 1e6))
                        f = m.to_dict()
                        if kind == "HEARTBEAT":
                            f["mode_name"] = str(mavutil.mode_string_v10(m))
                        r.fields.append(f)
                leftover = conn.mav.buf_len()  # bytes of a packet the file ends inside
            finally:
                conn.close()
    except (OSError, ValueError, struct.error) as err:
        raise LogFormatError(path, f"not a readable MAVLink tlog: {err}") from err
    finally:
        mavutil.mavlink = saved
    notes = [x.strip() for x in printed.getvalue().splitlines() if x.strip()]
    return Scan(counts, rows, np.asarray(times, dtype=np.float64), notes, int(leftover))


def is_vehicle(hb: dict[str, Any]) -> bool:
    """A HEARTBEAT of an autopilot (not of a ground station or a bare component)."""
    return bool(hb["autopilot"] != MAV_AUTOPILOT_INVALID and hb["type"] != MAV_TYPE_GCS)


def vehicle_of(
    rows: dict[tuple[int, int, str], Rows],
) -> tuple[tuple[int, int] | None, Vehicle, int]:
    """(system, component) that sends most autopilot HEARTBEATs, its vehicle, its autopilot."""
    best: tuple[int, tuple[int, int], dict[str, Any]] | None = None
    for (sysid, comp, kind), r in rows.items():
        beats = [f for f in r.fields if kind == "HEARTBEAT" and is_vehicle(f)]
        if beats and (best is None or len(beats) > best[0]):
            best = (len(beats), (sysid, comp), beats[0])
    if best is None:
        return None, Vehicle(), MAV_AUTOPILOT_INVALID
    _, who, hb = best
    mav_type = int(hb["type"])
    enum = dialect().enums["MAV_TYPE"]
    label = enum[mav_type].name if mav_type in enum else f"MAV_TYPE {mav_type}"
    return who, Vehicle(label, mav_type, f"HEARTBEAT type {mav_type}"), int(hb["autopilot"])


def boot_us(r: Rows) -> I64 | None:
    """The sender's clock [us] of each record (``time_usec``/``time_boot_ms``), if it has one."""
    f = r.fields[0]
    if "time_usec" in f:
        return np.array([int(x["time_usec"]) for x in r.fields], dtype=np.int64)
    if "time_boot_ms" in f:
        return np.array([int(x["time_boot_ms"]) for x in r.fields], dtype=np.int64) * 1000
    return None


def on_receive_clock(streams: Mapping[str, tuple[I64, I64]]) -> dict[str, I64]:
    """Each stream's vehicle clock [us] put on the receive clock, one offset per boot for all.

    ``streams`` maps a name to (vehicle clock [us], receive time [us]) of its records.
    A reboot (the vehicle's clock falling back by more than :data:`REBOOT_US` between
    records received one after the other, whichever stream they belong to) starts a
    new offset: the median of receive - vehicle time over every record of that boot.
    One offset for every stream keeps them on the vehicle's clock together: one per
    stream would shift each by where its own median falls when the receive clock runs
    at another speed (``cuav_flight.tlog``, 4.63x: RAW_IMU and ATTITUDE 2.35 s apart).
    """
    if not streams:
        return {}
    boot = np.concatenate([b for b, _ in streams.values()])
    recv = np.concatenate([r for _, r in streams.values()])
    order = np.argsort(recv, kind="stable")
    boot, recv = boot[order], recv[order]
    starts = np.flatnonzero(np.diff(boot) < -REBOOT_US) + 1  # first record of each new boot
    edges = recv[starts]
    segment = np.searchsorted(edges, recv, side="right")
    offsets = [int(np.median((recv - boot)[segment == s])) for s in range(len(edges) + 1)]
    off = np.asarray(offsets, dtype=np.int64)
    return {
        name: b + off[np.searchsorted(edges, r, side="right")] for name, (b, r) in streams.items()
    }


def receive_to_placed(
    streams: Mapping[str, tuple[I64, I64]], placed: Mapping[str, I64]
) -> Callable[[I64], I64]:
    """Receive time [us] -> the vehicle's clock as placed by :func:`on_receive_clock`.

    Linear between the records that have both, so a message without a clock of its
    own lands between the vehicle's records around it; before the first and after the
    last such record, the receive clock's own steps (identity when there are none).
    """
    if not placed:
        return lambda recv: recv
    recv = np.concatenate([streams[name][1] for name in placed])
    on = np.concatenate([placed[name] for name in placed])
    order = np.argsort(recv, kind="stable")
    xp, first = np.unique(recv[order], return_index=True)
    fp = on[order][first].astype(np.float64)

    def place(times: I64) -> I64:
        x = times.astype(np.float64)
        y = np.interp(x, xp, fp)
        y = np.where(x < xp[0], fp[0] + (x - xp[0]), y)
        y = np.where(x > xp[-1], fp[-1] + (x - xp[-1]), y)
        out: I64 = np.rint(y).astype(np.int64)
        return out

    return place


def gps_offset_us(st: Rows, recv_us: int) -> int | None:
    """UTC - vehicle clock [us] by the vehicle's GPS time (``SYSTEM_TIME``), or None.

    From the record received nearest ``recv_us`` among those with a GPS time
    (``time_unix_usec`` > 0; 0 before the GPS has one).
    """
    have = [
        (abs(tu - recv_us), int(f["time_unix_usec"]) - int(f["time_boot_ms"]) * 1000)
        for tu, f in zip(st.log_us, st.fields, strict=True)
        if int(f["time_unix_usec"]) > 0
    ]
    return min(have)[1] if have else None


def clock_note(boot: I64 | None, log_us: I64) -> str:
    """A warning when the receive times misrepresent the vehicle's own clock, else ``""``.

    Two ways seen in real tlogs: the receive clock runs at another speed than the
    vehicle's (``cuav_flight.tlog``: 4.6x, recorded from a replay?), or packets
    arrive in bursts (receive steps scattered far more than the vehicle's own).
    """
    if boot is None or len(boot) < 10:
        return ""
    d_boot, d_log = np.diff(boot), np.diff(log_us)
    ok = (d_boot > 0) & (d_boot < 10_000_000)  # within one boot, no long pause
    if ok.sum() < 5:
        return ""
    speed = float(d_boot[ok].sum() / max(int(d_log[ok].sum()), 1))
    hint = "--time-source header uses the vehicle's clock"
    if not 0.8 < speed < 1.25:
        return (
            f"the vehicle's clock advances {speed:.2f} x as fast as the tlog's receive clock "
            f"(was it recorded from a replay?): {hint}"
        )
    step = float(np.median(d_boot[ok]))
    jitter = float(np.median(np.abs(d_log[ok] - d_boot[ok])))
    if jitter > 0.25 * step:
        return (
            f"receive times scatter by {jitter / 1e3:.0f} ms (median) around the vehicle's own "
            f"{step / 1e3:.0f} ms steps (telemetry arrives in bursts): {hint}"
        )
    return ""


def mode_events(hb: Rows) -> list[tuple[int, LogEvent]]:
    """(receive us, event) at each change of the vehicle's HEARTBEAT mode, named by pymavlink."""
    out: list[tuple[int, LogEvent]] = []
    last = None
    for tu, f in zip(hb.log_us, hb.fields, strict=True):
        if not is_vehicle(f):
            continue
        mode = int(f["custom_mode"])
        if mode != last:
            out.append((tu, LogEvent(0.0, "mode", str(f["mode_name"]), mode)))
            last = mode
    return out


def text_events(st: Rows) -> list[tuple[int, LogEvent]]:
    """(receive us, event) per STATUSTEXT, code = severity; MAVLink 2 chunks (same id) joined."""
    out: list[tuple[int, LogEvent]] = []
    pending: dict[int, tuple[int, int, list[str]]] = {}
    for tu, f in zip(st.log_us, st.fields, strict=True):
        text, sev, tid = str(f["text"]), int(f["severity"]), int(f.get("id", 0))
        if tid == 0:
            out.append((tu, LogEvent(0.0, "message", text, sev)))
            continue
        start, _, parts = pending.get(tid, (tu, sev, []))
        parts.append(text)
        pending[tid] = (start, sev, parts)
        if len(text) < STATUSTEXT_CHUNK:
            out.append((start, LogEvent(0.0, "message", "".join(parts), sev)))
            del pending[tid]
    out += [(s, LogEvent(0.0, "message", "".join(p), sev)) for s, sev, p in pending.values()]
    return out
