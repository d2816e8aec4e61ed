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

import shutil
import sqlite3
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from itertools import islice
from pathlib import Path
from typing import Any

from flightlog.importers._inventory import TopicStats


def _wal_files(bag: Path) -> list[Path]:
    return sorted(p for p in bag.glob("*.db3-wal") if p.is_file() and p.stat().st_size > 0)


@contextmanager
def readable_bag(bag: Path) -> Iterator[tuple[Path, str | None]]:
    """``(directory to read, warning or None)``: ``bag`` itself, or a checkpointed copy
    when its sqlite3 storage has data in a write-ahead log."""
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
    return _batches(storages, wanted)


def _batches(storages: Sequence[Any], wanted: Sequence[Any]) -> Iterator[Batch]:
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
        where = f"WHERE topic_id IN ({','.join('?' * len(ids))}) ORDER BY timestamp"
        if len(ids) == 1:  # one connection: no topic column to split by
            cur = storage.dbconn.execute(f"SELECT timestamp, data FROM messages {where}", ids)
            while rows := list(islice(cur, FETCH)):
                yield connmap[ids[0]], [r[0] for r in rows], tuple([r[1] for r in rows])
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
                yield connmap[cid], times_c, tuple(data_c)
