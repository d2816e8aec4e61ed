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
"""

from __future__ import annotations

import shutil
import sqlite3
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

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
