"""A ROS 2 bag in sqlite3 storage opened without rosbags' reader, for the import's speed.

Why (issue 27): opening a bag, rosbags' sqlite3 storage counts each topic's messages
with a query joined over the whole ``messages`` table (no index on ``topic_id``), a
scan as long as reading every message, for counts the import never uses (they come
from ``metadata.yaml``).  :func:`open_sqlite_bag` opens such a bag the way rosbags
0.11 does -- the connections of ``metadata.yaml`` (ids, counts, digests, QoS), the
storage's own topics and message definitions, a typestore built and checked as
``AnyReader`` builds it -- but without the counting scan; the messages are then
fetched by :func:`.ros2_storage.sqlite_batches`' query, the rows rosbags yields.

Only the plain case is taken: ``metadata.yaml`` readable, sqlite3 storage, no
compression, CDR.  Whatever does not fit, or fails while opening, returns None and
the caller uses rosbags' reader, whose errors say what is wrong with the bag
(a storage error while fetching is :class:`StorageDamaged`: the caller reads again
with rosbags' reader for the same reason).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Sequence
from pathlib import Path, PurePath
from types import TracebackType
from typing import Any

from flightlog.importers.ros.ros2_storage import Batch, parse_metadata, storage_batches


class StorageDamaged(Exception):
    """The storage failed while its messages were fetched (read again with rosbags)."""


class _Storage:
    """One ``.db3`` file: its apsw connection and its ``topics`` as rosbags connections."""

    def __init__(self, dbconn: Any, connections: list[Any], msgdefs: dict[str, Any]) -> None:
        self.dbconn = dbconn
        self.connections = connections
        self.msgdefs = msgdefs
        """msgtype -> rosbags ``MessageDefinition`` stored in the file (schema >= 4)."""


class SqliteBag:
    """What the importer uses of an open ``AnyReader``, for one ROS 2 sqlite3 bag."""

    readers: tuple[()] = ()
    """No per-file indexes (``AnyReader.readers`` of a ROS 2 bag have none either)."""

    def __init__(self, connections: list[Any], storages: list[_Storage], typestore: Any) -> None:
        self.connections = connections
        self.storages = storages
        self.typestore = typestore

    def deserialize(self, rawdata: bytes, typ: str) -> object:
        """A CDR payload as a message object (``AnyReader.deserialize``, same errors)."""
        from rosbags.highlevel import AnyReaderError
        from rosbags.serde import SerdeError

        try:
            return self.typestore.deserialize_cdr(rawdata, typ)
        except SerdeError as err:
            raise AnyReaderError(*err.args) from None

    def batches(self, wanted: Sequence[Any], by_rowid: bool = False) -> Iterator[Batch]:
        """The messages of ``wanted`` in batches (:func:`.ros2_storage.storage_batches`)."""
        import apsw

        try:
            yield from storage_batches(self.storages, wanted, by_rowid)
        except apsw.Error as err:
            raise StorageDamaged(str(err)) from err

    def close(self) -> None:
        """Close every storage file."""
        for s in self.storages:
            s.dbconn.close()
        self.storages = []

    def __enter__(self) -> SqliteBag:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def open_sqlite_bag(bag: Path, default_typestore: Any) -> SqliteBag | None:
    """``bag`` opened as rosbags 0.11's ``AnyReader([bag], default_typestore=...)`` opens
    it, without the counting scan (``default_typestore``: a rosbags ``Stores`` member or
    None); None when it is not a plain sqlite3 bag or anything fails (rosbags says why)."""
    storages: list[_Storage] = []
    try:
        info = parse_metadata((bag / "metadata.yaml").read_text())
        meta = info["rosbag2_bagfile_information"]
        mode = str(meta.get("compression_mode", "") or "").lower()
        if meta["version"] > 9 or meta["storage_identifier"] != "sqlite3":
            return None
        if mode not in ("", "none"):
            return None
        paths = [bag / PurePath(x).name for x in meta["relative_file_paths"]]
        if not paths or not all(p.is_file() for p in paths):
            return None
        connections = _connections(meta)
        if any(c.ext.serialization_format != "cdr" for c in connections):
            return None
        for p in paths:
            storages.append(_open_storage(p))
        connections = [_with_msgdef(c, storages) for c in connections]
        typestore = _typestore(connections, default_typestore)
    except Exception:  # rosbags' reader reports what is wrong
        for s in storages:
            s.dbconn.close()
        return None
    return SqliteBag(connections, storages, typestore)


def _connections(meta: dict[str, Any]) -> list[Any]:
    """The bag's connections from ``metadata.yaml`` (rosbags' ``DirectoryReader.open``)."""
    from rosbags.interfaces import (
        Connection,
        ConnectionExtRosbag2,
        MessageDefinition,
        MessageDefinitionFormat,
    )
    from rosbags.rosbag2.metadata import parse_qos

    none = MessageDefinition(MessageDefinitionFormat.NONE, "")
    return [
        Connection(
            id=idx + 1,
            topic=x["topic_metadata"]["name"],
            msgtype=x["topic_metadata"]["type"],
            msgdef=none,
            digest=x["topic_metadata"].get("type_description_hash", ""),
            msgcount=x["message_count"],
            ext=ConnectionExtRosbag2(
                serialization_format=x["topic_metadata"]["serialization_format"],
                offered_qos_profiles=parse_qos(x["topic_metadata"].get("offered_qos_profiles", [])),
            ),
            owner=None,
        )
        for idx, x in enumerate(meta["topics_with_message_count"])
    ]


def _with_msgdef(conn: Any, storages: Sequence[_Storage]) -> Any:
    """``conn`` with the first definition of its type a storage file holds."""
    for s in storages:
        found = s.msgdefs.get(conn.msgtype)
        if found is not None:
            return conn._replace(msgdef=found)
    return conn


def _open_storage(path: Path) -> _Storage:
    """A ``.db3`` file opened read-only and ``immutable`` (rosbags' ``Sqlite3Reader._open``
    but for the per-topic counts, left 0)."""
    import apsw
    from rosbags.interfaces import (
        Connection,
        ConnectionExtRosbag2,
        MessageDefinition,
        MessageDefinitionFormat,
    )
    from rosbags.rosbag2.metadata import parse_qos

    conn = apsw.Connection(
        f"file:{path}?immutable=1", flags=apsw.SQLITE_OPEN_READONLY | apsw.SQLITE_OPEN_URI
    )
    try:
        cur = conn.cursor()
        tables = cur.execute(
            "SELECT count(*) FROM sqlite_master "
            "WHERE type='table' AND name IN ('messages', 'topics')"
        ).fetchall()
        if tables[0][0] != 2:
            raise ValueError("missing tables")
        cols = {x[1] for x in cur.execute("PRAGMA table_info(topics)")}
        if cur.execute("PRAGMA table_info(schema)").fetchall():
            version: Any = cur.execute("SELECT schema_version FROM schema").fetchall()[0][0]
            schema = int(version)
        else:
            schema = 2 if "offered_qos_profiles" in cols else 1
        fmtmap = {"ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL}
        msgdefs: dict[str, Any] = {}
        digests: list[tuple[str, str, str]] = []
        if schema >= 4:
            for name, enc, text, digest in cur.execute(
                "SELECT topic_type, encoding, encoded_message_definition, type_description_hash "
                "FROM message_definitions ORDER BY id"
            ):
                if enc != "ros2msg":
                    raise ValueError("not a ros2msg definition")
                msgdefs.setdefault(name, MessageDefinition(fmtmap[enc], text))
                digests.append((name, text, digest))
            _check_definitions(tuple(digests))
        if schema >= 4:
            query = (
                "SELECT id, name, type, serialization_format, offered_qos_profiles, "
                "type_description_hash FROM topics ORDER BY id"
            )
        else:  # (rosbags lists only topics with messages here: the others fetch nothing)
            qos = "offered_qos_profiles" if schema >= 2 else "''"
            query = (
                f"SELECT id, name, type, serialization_format, {qos}, '' FROM topics ORDER BY id"
            )
        none = MessageDefinition(MessageDefinitionFormat.NONE, "")
        storage = _Storage(conn, [], msgdefs)
        for cid, topic, msgtype, fmt, qos, digest in cur.execute(query):
            profiles = parse_qos(qos) if schema >= 2 else []
            storage.connections.append(
                Connection(
                    cid,
                    topic,
                    msgtype,
                    msgdefs.get(msgtype, none),
                    digest,
                    0,
                    ConnectionExtRosbag2(fmt, profiles),
                    None,
                )
            )
    except BaseException:
        conn.close()
        raise
    return storage


@functools.lru_cache(maxsize=32)
def _check_definitions(defs: tuple[tuple[str, str, str], ...]) -> None:
    """Each stored definition parses and hashes to its stored digest (rosbags asserts so)."""
    from rosbags.typesys import get_types_from_msg
    from rosbags.typesys.store import Typestore

    for name, text, digest in defs:
        store = Typestore()
        store.register(get_types_from_msg(text, name))
        if store.hash_rihs01(name) != digest:
            raise ValueError(f"definition of {name} does not match its hash")


def _typestore(connections: Sequence[Any], default: Any) -> Any:
    """The typestore ``AnyReader._open`` builds: the bag's definitions, else the types of
    the ``default`` store (a ``Stores`` member); every digest checked (a mismatch raises)."""
    from rosbags.interfaces import MessageDefinitionFormat

    defs = tuple(
        (c.msgtype, c.msgdef.format.name, c.msgdef.data, c.digest)
        for c in connections
        if c.msgdef.format != MessageDefinitionFormat.NONE
    )
    if not connections:
        return _built((), None)
    if not defs and default is None:
        raise ValueError("no type definitions and no default typestore")
    return _built(defs, None if defs else default)


@functools.lru_cache(maxsize=16)
def _built(defs: tuple[tuple[str, str, str, str], ...], default: Any) -> Any:
    """A typestore of ``defs`` (msgtype, format, text, digest) or of store ``default``'s types,
    cached: registering the Humble types takes tens of ms per import otherwise."""
    from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

    typs: dict[str, Any] = {}
    digests: dict[str, str] = {}
    for msgtype, fmt, text, digest in defs:
        if fmt == "MSG":
            typs.update(get_types_from_msg(text, msgtype))
        else:
            sep = "=" * 80 + "\n"
            if text.startswith(f"{sep}IDL: "):
                for part in text.split(sep)[1:]:
                    hdr, idl = part.split("\n", 1)
                    if not hdr.startswith("IDL: "):
                        raise ValueError("bad IDL header")
                    typs.update(get_types_from_idl(idl))
            else:
                typs.update(get_types_from_idl(text))
        if digest:
            digests[msgtype] = digest
    if default is not None:
        typs.update(get_typestore(default).fielddefs)
    store = get_typestore(Stores.EMPTY)
    store.register(typs)
    for msgtype, digest in digests.items():
        if store.hash_rihs01(msgtype) != digest:
            raise ValueError(f"{msgtype}: hash mismatch")
    return store
