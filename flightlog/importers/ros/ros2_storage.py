"""What a ROS 2 bag's sqlite3 storage holds, read without touching the input.

rosbags opens sqlite3 storage ``immutable`` (read-only, nothing written beside
the input), which is right for a closed bag but ignores a write-ahead log: a
recording whose recorder was killed leaves its last (or all) messages in
``NAME.db3-wal``, and rosbags then yields none of them although
``metadata.yaml`` counts them.  :func:`readable_bag` gives a bag rosbags can
read in full: the bag itself, or a temporary copy whose write-ahead log has
been checkpointed into the database (the input is never opened for writing).
:func:`sqlite_topics` counts each topic's messages and their time span from
the ``messages`` table, for ``flightlog info``.
Importing, :func:`sqlite_batches` fetches an open bag's messages from its storage
in batches of rows, in the order rosbags' reader yields them.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from functools import lru_cache
from itertools import islice
from pathlib import Path
from typing import Any

import numpy as np

from flightlog.errors import LogFormatError
from flightlog.importers.inventory import TopicStats


@lru_cache(maxsize=8)
def parse_metadata(text: str) -> Any:
    """``metadata.yaml``'s text parsed (YAML 1.2, ruamel's safe loader), once per text: an
    import reads it three times (mcap storage?, custom data, the connections).  Shared:
    never modify the result."""
    from ruamel.yaml import YAML

    return YAML(typ="safe").load(text)


def _wal_files(bag: Path) -> list[Path]:
    return sorted(p for p in bag.glob("*.db3-wal") if p.is_file() and p.stat().st_size > 0)


@contextmanager
def readable_bag(bag: Path, storage: Path | None = None) -> Iterator[tuple[Path, str | None]]:
    """``(directory to read, warning or None)``: ``bag`` itself, or a checkpointed copy
    when its sqlite3 storage has data in a write-ahead log, or (no ``metadata.yaml``) a
    temporary folder with the storage files linked and a ``metadata.yaml`` made from their
    own tables (:func:`storage_metadata`); ``storage``: the one ``.db3`` file the user named."""
    if not (bag / "metadata.yaml").is_file():
        with _with_metadata(bag, storage) as found:
            yield found
        return
    wal = _wal_files(bag)
    if not wal:
        yield bag, None
        return
    with tempfile.TemporaryDirectory(prefix="flightlog-wal-") as tmp:
        copy = Path(tmp) / bag.name
        copy.mkdir()
        for p in bag.iterdir():
            if p.is_file() and (p.name == "metadata.yaml" or p.suffix in (".db3", ".db3-wal")):
                shutil.copy2(p, copy / p.name)
        for db in copy.glob("*.db3"):
            con = sqlite3.connect(db)
            try:
                con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            finally:
                con.close()
        size = sum(p.stat().st_size for p in wal)
        names = ", ".join(p.name for p in wal)
        yield (
            copy,
            f"the sqlite3 storage keeps {size} bytes of messages in its write-ahead log "
            f"({names}; the recorder did not close the bag), which rosbags does not read: "
            "read from a checkpointed temporary copy (the input is unchanged)",
        )


@contextmanager
def _with_metadata(bag: Path, storage: Path | None) -> Iterator[tuple[Path, str]]:
    dbs = [storage] if storage is not None and storage.suffix == ".db3" else []
    dbs = dbs or sorted(p for p in bag.glob("*.db3") if p.is_file())
    if not dbs:
        raise LogFormatError(bag, "a ROS 2 bag without metadata.yaml and without .db3 storage")
    meta = storage_metadata(dbs)
    with tempfile.TemporaryDirectory(prefix="flightlog-bag-") as tmp:
        folder = Path(tmp) / bag.name
        folder.mkdir()
        for db in dbs:
            (folder / db.name).symlink_to(db.resolve())
        (folder / "metadata.yaml").write_text(json.dumps(meta, indent=1))  # JSON is YAML
        topics = meta["rosbag2_bagfile_information"]["topics_with_message_count"]
        yield (
            folder,
            f"no metadata.yaml beside {', '.join(db.name for db in dbs)}: its {len(topics)} "
            "topic(s), types and counts were read from the sqlite3 storage's own tables "
            "(QoS profiles as stored; 'ros2 bag reindex' writes the file)",
        )


def storage_metadata(dbs: Sequence[Path]) -> dict[str, Any]:
    """A rosbag2 ``metadata.yaml`` (version 4) for sqlite3 storage files that lost theirs,
    from their ``topics`` and ``messages`` tables (the tables of rosbag2's sqlite3 storage
    since Dashing: ``topics(id, name, type, serialization_format, offered_qos_profiles)``,
    ``messages(id, topic_id, timestamp, data)``), opened ``immutable``."""
    topics: dict[str, dict[str, Any]] = {}
    first: int | None = None
    last: int | None = None
    for db in dbs:
        try:
            con = sqlite3.connect(f"{db.resolve().as_uri()}?immutable=1", uri=True)
            try:
                cols = {row[1] for row in con.execute("PRAGMA table_info(topics)")}
                if not {"id", "name", "type"} <= cols:
                    raise LogFormatError(
                        db, "a .db3 file without metadata.yaml and without a ROS 2 topics table"
                    )
                fmt = "topics.serialization_format" if "serialization_format" in cols else "'cdr'"
                qos = "topics.offered_qos_profiles" if "offered_qos_profiles" in cols else "''"
                rows = con.execute(
                    f"SELECT topics.name, topics.type, {fmt}, {qos}, COUNT(messages.id), "
                    "MIN(messages.timestamp), MAX(messages.timestamp) FROM topics "
                    "LEFT JOIN messages ON messages.topic_id = topics.id GROUP BY topics.id"
                ).fetchall()
            finally:
                con.close()
        except sqlite3.Error as err:
            raise LogFormatError(
                db, f"a .db3 file without metadata.yaml whose tables cannot be read ({err})"
            ) from err
        for name, typ, ser, profiles, count, lo, hi in rows:
            row = topics.setdefault(
                str(name),
                {
                    "topic_metadata": {
                        "name": str(name),
                        "type": str(typ),
                        "serialization_format": str(ser or "cdr"),
                        "offered_qos_profiles": str(profiles or ""),
                    },
                    "message_count": 0,
                },
            )
            row["message_count"] += int(count)
            if lo is not None:
                first = int(lo) if first is None else min(first, int(lo))
                last = int(hi) if last is None else max(last, int(hi))
    duration = 0 if first is None or last is None else last - first
    return {
        "rosbag2_bagfile_information": {
            "version": 4,
            "storage_identifier": "sqlite3",
            "relative_file_paths": [db.name for db in dbs],
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": first or 0},
            "message_count": sum(r["message_count"] for r in topics.values()),
            "topics_with_message_count": list(topics.values()),
            "compression_format": "",
            "compression_mode": "",
        }
    }


def sqlite_topics(bag: Path) -> dict[str, TopicStats]:
    """topic -> message count and first/last time [ns] of every ``.db3`` file of ``bag``
    (opened ``immutable``: read only, nothing written); {} when it cannot be queried."""
    out: dict[str, TopicStats] = {}
    query = (
        "SELECT topics.name, topics.type, COUNT(messages.id), MIN(messages.timestamp), "
        "MAX(messages.timestamp) FROM topics LEFT JOIN messages "
        "ON messages.topic_id = topics.id GROUP BY topics.id"
    )
    for db in sorted(bag.glob("*.db3")):
        try:
            con = sqlite3.connect(f"{db.resolve().as_uri()}?immutable=1", uri=True)
            try:
                rows = con.execute(query).fetchall()
            finally:
                con.close()
        except sqlite3.Error:
            return {}
        for name, typ, count, first, last in rows:
            s = TopicStats(str(name), str(typ), int(count), first, last)
            if s.topic in out:
                out[s.topic].merge(s)
            else:
                out[s.topic] = s
    return out


Batch = tuple[Any, list[int], tuple[bytes, ...]]
"""One connection's messages of a fetch: (connection, log times [ns], raw payloads)."""
FETCH = 8192
"""Rows fetched from sqlite3 per batch (a few MB of payloads in flight)."""


def sqlite_batches(reader: Any, wanted: Sequence[Any]) -> Iterator[Batch] | None:
    """The messages of ``wanted`` (rosbags connections of an open ``AnyReader``) in batches,
    straight from the bag's sqlite3 storage: the rows rosbags' ``messages()`` yields, in
    its order (per storage file, by timestamp), without a Python generator per message.

    None when the bag is not a single ROS 2 bag in uncompressed sqlite3 storage (the
    caller uses rosbags' own loop then).

    Why: rosbags' loop (a query joined with ``topics``, a heap merge, a tuple per message)
    costs about 3 us per message, the batches about 0.7 (``benchmarks/bench_import.py``).
    """
    if len(getattr(reader, "readers", ())) != 1:
        return None
    bag = reader.readers[0]
    storages = getattr(getattr(bag, "storage", None), "storages", None)
    meta = getattr(getattr(bag, "storage", None), "metadata", None)
    if not storages or meta is None or meta.compression_mode not in (None, "", "none"):
        return None
    if not all(type(s).__name__ == "Sqlite3Reader" and s.dbconn is not None for s in storages):
        return None
    return storage_batches(storages, wanted)


class OutOfOrder(Exception):
    """A connection's messages go back in time in rowid order (fetch them by timestamp)."""


def storage_batches(
    storages: Sequence[Any], wanted: Sequence[Any], by_rowid: bool = False
) -> Iterator[Batch]:
    """The batches of :func:`sqlite_batches` from open storage files (each with ``connections``
    and an apsw ``dbconn``).

    ``by_rowid``: the table read in rowid order (a plain scan, about 10 % faster than
    following the timestamp index), for callers whose connections feed independent
    handlers: each connection's rows come in rosbags' order as long as its timestamps do
    not decrease (the index orders equal timestamps by rowid), else :class:`OutOfOrder`
    is raised (read again by timestamp).
    """
    last: dict[int, int] = {}
    for storage in storages:
        connmap = {}
        for x in storage.connections:  # as rosbags' DirectoryReader.messages matches them
            for y in wanted:
                same = y.topic == x.topic and y.msgtype == x.msgtype and y.ext == x.ext
                if same and (not x.digest or not y.digest or y.digest == x.digest):
                    connmap[x.id] = y
                    break
        if not connmap:
            continue
        ids = sorted(connmap)
        where = f"WHERE topic_id IN ({','.join('?' * len(ids))})"
        where += "" if by_rowid else " ORDER BY timestamp"
        if len(ids) == 1:  # one connection: no topic column to split by
            conn = connmap[ids[0]]
            cur = storage.dbconn.execute(f"SELECT timestamp, data FROM messages {where}", ids)
            while rows := list(islice(cur, FETCH)):
                times = [r[0] for r in rows]
                if by_rowid:
                    _check_order(last, conn.id, times)
                yield conn, times, tuple([r[1] for r in rows])
            continue
        cur = storage.dbconn.execute(f"SELECT topic_id, timestamp, data FROM messages {where}", ids)
        while rows := list(islice(cur, FETCH)):
            by: dict[int, tuple[list[int], list[bytes]]] = {}
            for cid, t, d in rows:
                entry = by.get(cid)
                if entry is None:
                    entry = by[cid] = ([], [])
                entry[0].append(t)
                entry[1].append(d)
            for cid, (times_c, data_c) in by.items():
                if by_rowid:
                    _check_order(last, connmap[cid].id, times_c)
                yield connmap[cid], times_c, tuple(data_c)


def _check_order(last: dict[int, int], cid: int, times: list[int]) -> None:
    """Raise :class:`OutOfOrder` unless ``times`` continue connection ``cid``'s times
    (``last``: the latest time per connection so far) without going back."""
    t = np.array(times, np.int64)
    if t[0] < last.get(cid, t[0]) or bool((t[1:] < t[:-1]).any()):
        raise OutOfOrder(cid)
    last[cid] = int(t[-1])
