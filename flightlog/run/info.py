"""What is in a log: the facts behind ``flightlog info``.

:func:`describe` turns a :class:`~flightlog.log.types.FlightLog` into a JSON-ready
dict: the streams flightlog made (source, columns with their units, sample
counts, rates, time steps and gaps), every topic of the file like ``ros2 bag
info`` / ``mcap info`` (type, message count as the format's own library counts
it, rate, time span, the role it feeds, if any), the log's events (mode changes,
logged messages), anomalies with their time (:func:`anomalies`), conversions,
warnings, time source and start time; :func:`format_text` and
:func:`render_rich` print it for people, plain or as rich tables (the text views
list the first :data:`SHOWN_EVENTS` events, the JSON all of them).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Any

import numpy as np

from controller import COLUMN_UNITS
from flightlog.log.align import stream_gaps
from flightlog.log.types import FlightLog, mean_rate
from flightlog.log.verdict import Verdict, judge

SHOWN_GAPS = 10
"""Largest gaps listed in the text views (JSON lists them all)."""
SHOWN_EVENTS = 40
"""Log events (mode changes, messages) listed in the text views (JSON lists them all)."""


def _clean(value: Any) -> Any:
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python, tuples -> lists."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def stream_info(log: FlightLog, role: str) -> dict[str, Any]:
    """Counts, rate, time steps and gaps of one stream (times in s, steps in s)."""
    df = log[role]
    t = df["t"].to_numpy(dtype=np.float64)
    out: dict[str, Any] = {
        "role": role,
        "source": log.metadata.topic_map.get(role, ""),
        "columns": [c for c in df.columns if c != "t"],
        "units": {c: COLUMN_UNITS.get(c, "") for c in df.columns},
        "count": len(t),
        "t_first": float(t[0]) if len(t) else None,
        "t_last": float(t[-1]) if len(t) else None,
        "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
        "rate_hz": None,
        "dt_median_s": None,
        "dt_min_s": None,
        "dt_max_s": None,
    }
    if len(t) >= 2:
        dt = np.diff(t)
        med = float(np.median(dt))
        out.update(
            rate_hz=mean_rate(len(t), float(t[0]), float(t[-1])),
            dt_median_s=med,
            dt_min_s=float(dt.min()),
            dt_max_s=float(dt.max()),
        )
    gaps = stream_gaps(role, t)
    out["gaps"] = [{"start": g.start, "end": g.end, "duration": g.duration} for g in gaps]
    out["gap_total_s"] = float(sum(g.duration for g in gaps))
    return out


def start_time_text(start_ns: int) -> str | None:
    """ISO 8601 UTC of an absolute start [ns since the epoch], None when unknown (0)."""
    if not start_ns:
        return None
    stamp = datetime.fromtimestamp(start_ns / 1e9, tz=UTC)
    return stamp.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def topic_list(log: FlightLog) -> list[dict[str, Any]]:
    """Every topic of the file (``metadata.extra["topics"]``, filled by the importer); for a
    DataFlash or tlog, every message type with its count (``extra["messages_by_type"]``)."""
    md = log.metadata
    table = md.extra.get("topics") or {}
    if not table and md.extra.get("messages_by_type"):
        kind = {"tlog": "MAVLink message"}.get(md.format, "DataFlash record")
        roles: dict[str, list[str]] = {}
        for role, source in md.topic_map.items():
            roles.setdefault(source.split(".")[0].split("[")[0], []).append(role)
        rows = []
        for name, n in sorted(md.extra["messages_by_type"].items()):
            row: dict[str, Any] = {"topic": name, "type": kind, "messages": int(n), "decoded": None,
                   "t_first": None, "t_last": None, "rate_hz": None,
                   "roles": roles.get(name, [])}  # fmt: skip
            used = [r for r in roles.get(name, []) if r in log]
            if used:  # the span and rate of what was read of it (the stream's)
                t = log[used[0]]["t"].to_numpy(dtype=np.float64)
                row.update(decoded=len(t), t_first=float(t[0]), t_last=float(t[-1]),
                           rate_hz=mean_rate(len(t), float(t[0]), float(t[-1])))  # fmt: skip
            rows.append(row)
        return rows
    return [{"topic": name, **row} for name, row in table.items()]


def anomalies(log: FlightLog) -> dict[str, Any]:
    """The log's anomalies, with their time: what the log shows (attitude jumps against the
    gyro) and what the default controller's replay of it detects (a launch without a throw,
    a handover before any launch, a drop after the handover); see :mod:`controller.events`
    and :mod:`flightlog.log.anomalies`."""
    from controller import ControllerParams
    from flightlog.errors import FlightlogError
    from flightlog.run.replay import replay_log

    params = ControllerParams()
    out: dict[str, Any] = {"variant": params.variant, "items": [], "note": None}
    try:
        found = replay_log(log, params).trace.events.anomalies
    except FlightlogError as err:  # no IMU stream, say: the log's own checks only
        from flightlog.log.anomalies import log_anomalies

        found = log_anomalies(log)
        out["note"] = f"the controller could not replay this log ({err})"
    out["items"] = [a.to_dict() for a in found]
    return out


def describe(log: FlightLog, with_anomalies: bool = True) -> dict[str, Any]:
    """JSON-ready summary of ``log`` (see the module docstring)."""
    md = log.metadata
    info = {
        "verdict": judge(log).to_dict(),
        "source": md.source,
        "format": md.format,
        "time_source": md.time_source,
        "start_ns": md.start_ns,
        "start_utc": start_time_text(md.start_ns),
        "duration_s": log.duration,
        "streams": [stream_info(log, r) for r in log.streams if r in log],
        "topics": topic_list(log),
        "events": [e.to_dict() for e in log.events],
        "topic_map": dict(md.topic_map),
        "conversions": list(md.conversions),
        "warnings": list(md.warnings),
        "extra": {k: v for k, v in md.extra.items() if k != "topics"},
    }
    if with_anomalies:
        info["anomalies"] = anomalies(log)
    cleaned: dict[str, Any] = _clean(info)
    return cleaned


def _ms(x: float | None) -> str:
    return "-" if x is None else f"{x * 1e3:.1f}"


def _row(s: dict[str, Any]) -> list[str]:
    rate = "-" if s["rate_hz"] is None else f"{s['rate_hz']:.1f}"
    steps = f"{_ms(s['dt_median_s'])}/{_ms(s['dt_min_s'])}/{_ms(s['dt_max_s'])}"
    gaps = str(len(s["gaps"])) + (f" ({s['gap_total_s']:.2f} s)" if s["gaps"] else "")
    return [s["role"], s["source"], str(s["count"]), rate, steps, f"{s['duration_s']:.3f}", gaps]


HEADER = ["stream", "source", "samples", "rate Hz", "dt ms med/min/max", "span s", "gaps"]
TOPIC_HEADER = ["topic", "type", "messages", "rate Hz", "from s", "to s", "used as"]


def _num(x: float | None, fmt: str) -> str:
    return "-" if x is None else format(x, fmt)


def _topic_row(r: dict[str, Any]) -> list[str]:
    count = "-" if r["messages"] is None else str(r["messages"])
    if r["decoded"] is not None and r["decoded"] != r["messages"]:
        count += f" ({r['decoded']} read)"
    return [
        r["topic"],
        r["type"],
        count,
        _num(r["rate_hz"], ".1f"),
        _num(r["t_first"], ".3f"),
        _num(r["t_last"], ".3f"),
        ", ".join(r["roles"]) or "-",
    ]


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    rows = [header, *rows]
    widths = [max(len(r[i]) for r in rows) for i in range(len(header))]
    return [
        "  " + "  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows
    ]


def _largest_gaps(info: dict[str, Any]) -> list[str]:
    """The largest gaps; one gap shared by streams of one message (imu and attitude of a
    sensor_msgs/Imu) is listed once, naming them all."""
    roles: dict[tuple[float, float], list[str]] = {}
    for s in info["streams"]:
        for g in s["gaps"]:
            roles.setdefault((g["start"], g["duration"]), []).append(s["role"])
    gaps = sorted(roles.items(), key=lambda kv: -kv[0][1])
    return [
        f"{', '.join(who)}: {d:.3f} s without data at t = {t0:.3f} s"
        for (t0, d), who in gaps[:SHOWN_GAPS]
    ]


def _heading(info: dict[str, Any]) -> list[tuple[str, str]]:
    how = info["extra"].get("start_time_source")
    start = info["start_utc"] or "unknown"
    if info["start_utc"] and how:
        start += f" ({how})"
    rows = [
        ("format", info["format"]),
        ("start", start),
        ("duration", f"{info['duration_s']:.3f} s"),
        ("time source", info["time_source"]),
    ]
    prov = info["extra"].get("provenance")
    if prov:  # a simulated log: the controller that flew it (flightlog.log.provenance)
        rows.append(
            ("flown by", f"{prov.get('variant')} (parameters {prov.get('params_digest')}), "
             f"scenario {prov.get('scenario')}, seed {prov.get('seed')}")
        )  # fmt: skip
    return rows


def _event_lines(info: dict[str, Any]) -> list[str]:
    """One line per log event (mode change or message), the first :data:`SHOWN_EVENTS`."""
    events = info.get("events", [])
    lines = []
    for e in events[:SHOWN_EVENTS]:
        what = f"mode {e['text']}" if e["kind"] == "mode" else f"message: {e['text']}"
        code = f" ({e['code']})" if e["kind"] == "mode" and e["code"] is not None else ""
        lines.append(f"{e['t']:.3f} s {what}{code}")
    if len(events) > SHOWN_EVENTS:
        lines.append(f"... {len(events) - SHOWN_EVENTS} more (--json lists them all)")
    return lines


def _anomaly_lines(info: dict[str, Any]) -> tuple[str, list[str]]:
    """Title and lines of the anomalies section."""
    a = info.get("anomalies") or {}
    title = f"anomalies (log checks, and a replay with the default controller, {a.get('variant')})"
    lines = [f"{x['t']:.3f} s  {x['kind']}: {x['text']}" for x in a.get("items", [])]
    if a.get("note"):
        lines.append(str(a["note"]))
    return title, lines


def _verdict_lines(info: dict[str, Any]) -> list[str]:
    """The verdict first (:mod:`flightlog.log.verdict`), then each piece of its evidence."""
    d = info.get("verdict")
    if not isinstance(d, dict):
        return []
    v = Verdict.from_dict(d)
    return [f"verdict: {v.kind} ({v.confidence} confidence)", *(f"  - {e}" for e in v.evidence)]


def format_text(info: dict[str, Any]) -> str:
    """Plain-text view of :func:`describe`'s output."""
    lines = [*_verdict_lines(info), info["source"]]
    lines += [f"  {k:<12}{v}" for k, v in _heading(info)]
    lines.append("streams")
    lines += _table(HEADER, [_row(s) for s in info["streams"]])
    if info["topics"]:
        lines.append(f"topics in the file ({len(info['topics'])})")
        lines += _table(TOPIC_HEADER, [_topic_row(r) for r in info["topics"]])
    sections = [
        ("largest gaps", _largest_gaps(info)),
        ("events", _event_lines(info)),
        ("conversions", info["conversions"]),
        ("warnings", info["warnings"]),
    ]
    if "anomalies" in info:
        sections.append(_anomaly_lines(info))
    for title, items in sections:
        lines.append(f"{title}" + ("" if items else ": none"))
        lines += [f"  - {x}" for x in items]
    return "\n".join(lines)


def render_rich(info: dict[str, Any], console: Any) -> None:
    """Print :func:`describe`'s output as rich tables on a ``rich.console.Console``."""
    from rich.table import Table

    head = Table.grid(padding=(0, 2))
    for k, v in _heading(info):
        head.add_row(f"[bold]{k}", v)
    for i, line in enumerate(_verdict_lines(info)):
        console.print(line, style="bold" if i == 0 else None, markup=False, highlight=False)
    console.print(f"[bold]{info['source']}")
    console.print(head)
    table = Table(title="streams", title_justify="left")
    for i, name in enumerate(HEADER):
        numeric = 2 <= i <= 5
        table.add_column(
            name, justify="right" if numeric else "left", no_wrap=i != 1, overflow="fold"
        )
    for s in info["streams"]:
        table.add_row(*_row(s))
    console.print(table)
    if info["topics"]:
        topics = Table(title=f"topics in the file ({len(info['topics'])})", title_justify="left")
        for i, name in enumerate(TOPIC_HEADER):
            topics.add_column(name, justify="right" if 2 <= i <= 5 else "left", overflow="fold")
        for r in info["topics"]:
            topics.add_row(*_topic_row(r))
        console.print(topics)
    sections = [
        ("largest gaps", _largest_gaps(info), ""),
        ("events", _event_lines(info), ""),
        ("conversions", info["conversions"], ""),
        ("warnings", info["warnings"], "yellow"),
    ]
    if "anomalies" in info:
        sections.append((*_anomaly_lines(info), "yellow"))
    for title, items, style in sections:
        console.print(f"[bold]{title}[/]" + ("" if items else ": none"))
        for x in items:
            console.print(f"  - {x}", style=style or None, markup=False, highlight=False)
