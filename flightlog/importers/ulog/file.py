"""What a ULog file says beyond its streams: every topic, the logged messages, the clock,
whether it ends cleanly.  Helpers of :mod:`flightlog.importers.ulog.importer`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from flightlog.importers.inventory import TopicStats, topic_row
from flightlog.log.types import FlightLog, LogEvent

GPS_TOPICS = ("sensor_gps", "vehicle_gps_position")
_RECORD_TYPES = np.zeros(256, dtype=np.bool_)
_RECORD_TYPES[[ord(c) for c in "BFIMPQARDLCSO"]] = True


def dataset(ulog: Any, topic: str, instance: int) -> dict[str, npt.NDArray[Any]] | None:
    """The data of ``topic`` instance ``instance`` (field name -> array), None when absent."""
    for d in ulog.data_list:
        if d.name == topic and d.multi_id == instance:
            data: dict[str, npt.NDArray[Any]] = d.data
            return data
    return None


@jit
def _walk_records(buf: npt.NDArray[np.uint8], valid: npt.NDArray[np.bool_]) -> int:
    """Bytes left over after the last whole record; -1 when the chain of records breaks."""
    n: int = buf.shape[0]
    pos = 16  # magic (7), version (1), timestamp (8)
    while pos + 3 <= n:
        size = int(buf[pos]) | (int(buf[pos + 1]) << 8)
        if not valid[buf[pos + 2]] or size == 0:
            return -1  # corruption or an unknown record: pyulog resyncs, we cannot tell
        if pos + 3 + size > n:
            return n - pos
        pos += 3 + size
    return n - pos


def truncated_bytes(path: Path) -> int:
    """Size of a partial record at the end of ``path`` (0: ends cleanly, -1: unknown)."""
    buf = np.memmap(path, dtype=np.uint8, mode="r")
    try:
        return int(_walk_records(np.asarray(buf), _RECORD_TYPES))
    finally:
        del buf


def utc_offset_us(ulog: Any) -> float | None:
    """Median UTC minus boot time [us] from GPS fixes, None without a fix."""
    for name in GPS_TOPICS:
        d = dataset(ulog, name, 0)
        if d is None or "time_utc_usec" not in d:
            continue
        ok = d["time_utc_usec"] > 0
        if "fix_type" in d:
            ok &= d["fix_type"] >= 2
        if ok.any():
            boot = d["timestamp"].astype(np.float64)
            if "timestamp_time_relative" in d:
                boot = boot + d["timestamp_time_relative"].astype(np.float64)
            return float(np.median(d["time_utc_usec"][ok].astype(np.float64) - boot[ok]))
    return None


def _severity(level: Any) -> int:
    n = int(level)
    return n - 48 if 48 <= n <= 55 else n


def events(ulog: Any, t0: int) -> list[LogEvent]:
    """The logged text messages (plain and tagged) as events; code = the syslog severity
    (0 emergency ... 7 debug; PX4 stores it as the ASCII digit)."""
    msgs = list(ulog.logged_messages)
    for tagged in getattr(ulog, "logged_messages_tagged", {}).values():
        msgs.extend(tagged)
    out = [
        LogEvent(
            (int(m.timestamp) - t0) * 1e-6,
            "message",
            str(m.message).strip(),
            _severity(m.log_level),
        )
        for m in msgs
    ]
    return sorted(out, key=lambda e: e.t)


ARMED = 2
"""``vehicle_status.arming_state`` of an armed vehicle (PX4 ``ARMING_STATE_ARMED``; 0 init,
1 standby, 2 armed, 3 standby error, 4 shutdown, 5 in-air restore)."""


def arming_states(ulog: Any, t0: int) -> list[dict[str, Any]]:
    """Each change of ``vehicle_status.arming_state``: ``{"t", "state", "armed"}`` (t in s)."""
    d = next((x for x in ulog.data_list if x.name == "vehicle_status" and x.multi_id == 0), None)
    if d is None or "arming_state" not in d.data:
        return []
    ts, state = d.data["timestamp"], d.data["arming_state"]
    out: list[dict[str, Any]] = []
    for t, s in zip(ts, state, strict=True):
        if not out or int(s) != out[-1]["state"]:
            out.append({"t": (int(t) - t0) * 1e-6, "state": int(s), "armed": int(s) == ARMED})
    return out


def topic_table(ulog: Any, log: FlightLog, t0: int) -> dict[str, dict[str, Any]]:
    """Every data set of the file: pyulog's count, time span, fields, the roles it feeds."""
    roles: dict[str, list[str]] = {}
    for role, source in log.metadata.topic_map.items():
        roles.setdefault(source.split(".", 1)[0], []).append(role)
    out: dict[str, dict[str, Any]] = {}
    for d in sorted(ulog.data_list, key=lambda x: (x.name, x.multi_id)):
        name = f"{d.name}:{d.multi_id}"
        ts = d.data["timestamp"].astype(np.int64)
        ok = ts[ts > 0]
        stats = TopicStats(
            name,
            d.name,
            len(ts),
            int(ok.min()) * 1000 if len(ok) else None,
            int(ok.max()) * 1000 if len(ok) else None,
        )
        fields = len([f for f in d.field_data if f.field_name != "timestamp"])
        used = [r for r in roles.get(name, [])]
        decoded = len(log[used[0]]) if used and used[0] in log else None
        out[name] = topic_row(stats, t0 * 1000, decoded, used, f"ULog {d.name} ({fields} fields)")
    return out
