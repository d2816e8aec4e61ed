"""What a damaged MCAP lost, said as precisely as the surviving records allow.

Exact counts come from a record that states the total: the file's Statistics
(only when the summary survived, i.e. damage in the middle) or the
``flightlog`` Metadata record that flightlog's writer puts at the *start* of
every file (total messages and last log time, so a truncated copy can still
say what it lost).  Otherwise the count is estimated from the cut-off chunk's
header (its uncompressed size divided by the mean message-record size of the
intact chunks) and the time range from that header's start and end times; what
followed that chunk is unknowable without an index and is said to be so.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mcap.records import Channel

from flightlog.importers._mcap_scan import ScanReport


def _expected(report: ScanReport) -> tuple[int | None, int | None, str]:
    """(total messages, last log time [ns], where that came from) if any record says so."""
    if report.statistics is not None and report.statistics.message_count:
        st = report.statistics
        return st.message_count, st.message_end_time, "the file's statistics record"
    fl = report.metadata.get("flightlog", {})
    if "messages" in fl:
        try:
            end = int(fl["end_ns"]) if "end_ns" in fl else None
            return (
                int(fl["messages"]),
                end,
                "the flightlog metadata record at the start of the file",
            )
        except ValueError:
            pass
    return None, None, ""


def describe_loss(
    report: ScanReport, channels: Mapping[int, Channel], start_ns: int
) -> tuple[str, dict[str, Any]] | None:
    """One warning line and its numbers, or None when nothing was lost."""
    if not report.truncated and not report.lost:
        return None
    recovered = report.messages
    expected, expected_end, source = _expected(report)
    per_msg = report.chunk_record_bytes / report.chunk_messages if report.chunk_messages else None
    last_ok = max(
        (c.last_ns for c in report.channels.values() if c.last_ns is not None), default=None
    )
    t_from: int | None = None
    t_to: int | None = expected_end
    estimate = 0
    for ch in report.lost:
        lo = ch.last_salvaged_ns if ch.last_salvaged_ns is not None else ch.start_ns
        t_from = lo if t_from is None or (lo is not None and lo < t_from) else t_from
        if ch.end_ns is not None:
            t_to = ch.end_ns if t_to is None else max(t_to, ch.end_ns)
        if ch.uncompressed_size is not None and per_msg:
            estimate += max(0, round((ch.uncompressed_size - ch.salvaged_bytes) / per_msg))
    if t_from is None:
        t_from = last_ok
    if report.truncated:
        head = (
            f"truncated MCAP: the file has {report.size} bytes and its last complete record "
            f"ends at byte {report.end_offset}"
        )
    else:
        head = "damaged MCAP"
    parts = [head]
    for ch in report.lost:
        salv = f", {ch.salvaged_messages} messages salvaged from it" if ch.salvaged_messages else ""
        parts.append(f"chunk at byte {ch.offset}: {ch.reason}{salv}")
    lost_n: int | None
    if expected is not None:
        lost_n = max(0, expected - recovered)
        count = f"lost {lost_n} of {expected} messages (exact, from {source})"
    elif estimate:
        lost_n = estimate
        count = (
            f"lost about {estimate} messages in the damaged chunk(s) (estimated from the chunk "
            "header; anything after it went with the rest of the file and cannot be counted)"
        )
    else:
        lost_n = None
        count = "the number of lost messages is unknown (no index or statistics survived)"

    def rel(ns: int | None) -> str:
        return "?" if ns is None else f"{(ns - start_ns) * 1e-9:.3f}"

    if lost_n == 0:
        parts.append(f"all {recovered} messages recovered (per {source}); only the index is lost")
    else:
        salvaged = sum(ch.salvaged_messages for ch in report.lost)
        extra = f" and {salvaged} salvaged from damaged ones" if salvaged else ""
        parts.append(f"recovered {recovered} messages ({report.chunks} intact chunks{extra})")
        parts.append(count)
        if t_to is not None:
            parts.append(f"lost log time t = {rel(t_from)} s to {rel(t_to)} s")
        else:
            parts.append(
                f"lost log time from t = {rel(t_from)} s to the unknown end of the recording"
            )
    topics = sorted({channels[c].topic for c in report.channels if c in channels})
    numbers: dict[str, Any] = {
        "truncated": report.truncated,
        "end_offset": report.end_offset,
        "size": report.size,
        "messages_recovered": recovered,
        "messages_lost": lost_n,
        "exact": expected is not None,
        "lost_from_ns": t_from,
        "lost_to_ns": t_to,
        "chunks_recovered": report.chunks,
        "chunks_lost": len(report.lost),
        "topics_recovered": topics,
    }
    return "; ".join(parts), numbers
