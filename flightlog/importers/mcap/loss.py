"""What a damaged MCAP lost, said as precisely as the surviving records allow.

Exact counts come from a record that states the total: the file's Statistics
(only when the summary survived, i.e. damage in the middle), the
``flightlog`` Metadata record that flightlog's writer puts at the *start* of
every file (total messages and last log time, so a truncated copy can still
say what it lost), or the message index records after each damaged chunk.
Otherwise the count is estimated from the cut-off chunk's header (its
uncompressed size divided by the mean message-record size of the intact
chunks) and the time range from that header's start and end times; what
followed that chunk is unknowable without an index and is said to be so.

Whatever the scan saw, what was read is held against the per-channel counts of
the Statistics record; any channel short of them is named with its numbers,
so no loss is silent even when no damaged record was noticed.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from mcap.records import Channel

from flightlog.importers.limits import Shortfall, most_messages, shortfall
from flightlog.importers.mcap.scan import LostChunk, ScanReport


def _expected(report: ScanReport) -> tuple[int | None, int | None, str]:
    """(total messages, last log time [ns], where that came from) if any record says so
    (a total more than the file can hold is damage, not a count)."""
    most = most_messages(report.size)
    st = report.statistics
    if st is not None and 0 < st.message_count <= most:
        return st.message_count, st.message_end_time, "the file's statistics record"
    fl = report.metadata.get("flightlog", {})
    if "messages" in fl:
        try:
            total = int(fl["messages"])
            end = int(fl["end_ns"]) if "end_ns" in fl else None
        except ValueError:
            return None, None, ""
        if 0 <= total <= most:
            return total, end, "the flightlog metadata record at the start of the file"
    return None, None, ""


def _by_topic(counts: Mapping[int, int], channels: Mapping[int, Channel]) -> dict[str, int]:
    out: dict[str, int] = {}
    for cid, n in counts.items():
        name = channels[cid].topic if cid in channels else f"channel {cid}"
        out[name] = out.get(name, 0) + n
    return out


def _per_topic(report: ScanReport, channels: Mapping[int, Channel]) -> Shortfall | None:
    """Channels short of the statistics record's per-channel counts."""
    if report.statistics is None:
        return None
    read = _by_topic({c: k.messages for c, k in report.channels.items()}, channels)
    declared = _by_topic(dict(report.statistics.channel_message_counts), channels)
    return shortfall(read, declared, "the file's statistics record", report.size)


def _count(report: ScanReport, recovered: int, estimate: int) -> tuple[int | None, bool, str]:
    """(messages lost, exact?, the words for it)."""
    expected, _, source = _expected(report)
    if expected is not None:
        lost = max(0, expected - recovered)
        return lost, True, f"lost {lost} of {expected} messages (exact, from {source})"
    if report.lost and not report.truncated and all(c.indexed is not None for c in report.lost):
        lost = sum(max(0, (c.indexed or 0) - c.salvaged_messages) for c in report.lost)
        return lost, True, f"lost {lost} messages (exact, from the chunks' message indexes)"
    if estimate:
        return (
            estimate,
            False,
            f"lost about {estimate} messages in the damaged chunk(s) (estimated from the chunk "
            "header; anything after it went with the rest of the file and cannot be counted)",
        )
    return None, False, "the number of lost messages is unknown (no index or statistics survived)"


def _lost_times(ch: LostChunk) -> tuple[int | None, int | None]:
    """The log time range [ns] a damaged chunk lost: exact from its message index when the
    index was read, else from the last message salvaged (or the chunk's start) to its end."""
    if ch.missing_ns is not None:
        return ch.missing_ns
    if ch.indexed is not None and ch.salvaged_messages >= ch.indexed:
        return None, None  # everything it listed was read
    lo = ch.last_salvaged_ns if ch.last_salvaged_ns is not None else ch.start_ns
    return lo, ch.end_ns


def describe_loss(
    report: ScanReport, channels: Mapping[int, Channel], start_ns: int
) -> tuple[str, dict[str, Any]] | None:
    """One warning line and its numbers, or None when nothing was lost."""
    recovered = report.messages
    per_topic = _per_topic(report, channels)
    expected, expected_end, source = _expected(report)
    short = expected is not None and expected > recovered
    notes = list(report.bad_records)
    st = report.statistics
    if st is not None and st.message_count > most_messages(report.size):
        notes.append(
            f"the file's statistics record declares {st.message_count} messages in all, more "
            f"than a file of {report.size} bytes can hold: a damaged count, ignored"
        )
    damaged = report.truncated or report.lost or report.bad_time or notes
    if not (damaged or short or per_topic):
        return None
    per_msg = report.chunk_record_bytes / report.chunk_messages if report.chunk_messages else None
    last_ok = max(
        (c.last_ns for c in report.channels.values() if c.last_ns is not None), default=None
    )
    t_from: int | None = None
    t_to: int | None = expected_end if report.truncated else None
    estimate = 0
    for ch in report.lost:
        lo, hi = _lost_times(ch)
        t_from = lo if t_from is None or (lo is not None and lo < t_from) else t_from
        if hi is not None:
            t_to = hi if t_to is None else max(t_to, hi)
        if ch.uncompressed_size is not None and per_msg:
            estimate += max(0, round((ch.uncompressed_size - ch.salvaged_bytes) / per_msg))
    if t_from is None and report.truncated:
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
    parts.extend(notes)
    if report.bad_time:
        n = sum(report.bad_time.values())
        where = ", ".join(
            f"{t} {k}" for t, k in sorted(_by_topic(report.bad_time, channels).items())
        )
        parts.append(
            f"{n} message(s) with a log time past the int64 nanosecond range (year 2262) "
            f"dropped ({where})"
        )
    lost_n, exact, count = _count(report, recovered, estimate)

    def rel(ns: int | None) -> str:
        return "?" if ns is None else f"{(ns - start_ns) * 1e-9:.3f}"

    missing = per_topic is not None and bool(per_topic.missing)
    unknown = lost_n is None and bool(report.lost or report.truncated)
    if not (missing or unknown or (lost_n or 0) > 0):
        if lost_n == 0:
            only = "; only the index is lost" if report.truncated else ""
            parts.append(
                f"all {recovered} messages recovered (per {source or 'the indexes'}){only}"
            )
        if per_topic is not None:
            parts.append(per_topic.text())
    else:
        salvaged = sum(ch.salvaged_messages for ch in report.lost)
        extra = f" and {salvaged} salvaged from damaged ones" if salvaged else ""
        parts.append(f"recovered {recovered} messages ({report.chunks} intact chunks{extra})")
        if per_topic is not None and per_topic.missing and source == per_topic.source:
            count = count.replace(f"from {source})", f"from {source}: {per_topic.detail()})")
            per_topic = dataclasses.replace(per_topic, missing={})
        parts.append(count)
        if per_topic is not None and per_topic.text():
            parts.append(per_topic.text())
        if t_from is None and t_to is None:
            pass  # nothing says when
        elif report.lost or report.truncated:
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
        "exact": exact,
        "lost_from_ns": t_from,
        "lost_to_ns": t_to,
        "chunks_recovered": report.chunks,
        "chunks_lost": len(report.lost),
        "topics_recovered": topics,
        "bad_time": sum(report.bad_time.values()),
        "per_topic": per_topic.numbers() if per_topic is not None else None,
    }
    return "; ".join(parts), numbers
