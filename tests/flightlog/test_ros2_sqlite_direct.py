"""The ROS 2 sqlite3 bag opened without rosbags' reader (:mod:`flightlog.importers.ros.ros2_sqlite`)
imports what rosbags' reader imports: the same frames, warnings and loss figures, also
when a topic's times go back in rowid order, rows are missing or the storage is damaged."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pandas as pd
import pytest

import flightlog.importers.ros.bags as rosbag_mod
from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions, get_importer
from flightlog.importers.ros.ros2_sqlite import open_sqlite_bag
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogMetadata
from flightlog.writers.rosbag import Ros2BagWriter

OPTS = ImportOptions(progress=False)


def _bag(tmp_path: Path) -> Path:
    """A throw's IMU (``sensor_msgs/Imu``) and attitude (``QuaternionStamped``) topics."""
    df = synthetic_throw(rate=400.0, noise=0.02, seed=3)
    imu = df[["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]]
    att = df[["t", "q_w", "q_x", "q_y", "q_z"]].iloc[::4].reset_index(drop=True)
    log = FlightLog({"imu": imu, "attitude": att}, LogMetadata(start_ns=1_700_000_000 * 10**9))
    return Ros2BagWriter("sqlite3").write(log, tmp_path / "bag")


def _read(bag: Path, direct: bool, monkeypatch: pytest.MonkeyPatch) -> FlightLog:
    with monkeypatch.context() as m:
        if not direct:
            m.setattr(rosbag_mod, "open_sqlite_bag", lambda *_: None)
        return get_importer("ros2bag").read(bag, OPTS)


def _assert_same(a: FlightLog, b: FlightLog) -> None:
    assert sorted(a.streams) == sorted(b.streams)
    for role in a.streams:
        pd.testing.assert_frame_equal(a[role], b[role])
    assert a.metadata.warnings == b.metadata.warnings
    assert a.metadata.extra == b.metadata.extra
    assert a.metadata.topic_map == b.metadata.topic_map


def test_opens_a_plain_bag_with_rosbags_connections(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores

    bag = _bag(tmp_path)
    direct = open_sqlite_bag(bag, Stores.ROS2_HUMBLE)
    assert direct is not None
    with direct, AnyReader([bag]) as ref:
        mine = [(c.id, c.topic, c.msgtype, c.digest, c.msgcount, c.ext) for c in direct.connections]
        theirs = [(c.id, c.topic, c.msgtype, c.digest, c.msgcount, c.ext) for c in ref.connections]
        assert mine == theirs
        for c in ref.connections:
            assert direct.typestore.hash_rihs01(c.msgtype) == ref.typestore.hash_rihs01(c.msgtype)


def test_same_log_as_rosbags_reader(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _bag(tmp_path)
    _assert_same(_read(bag, True, monkeypatch), _read(bag, False, monkeypatch))


def test_times_going_back_in_rowid_order(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Rows whose timestamps are not in rowid order: read by timestamp, as rosbags reads."""
    bag = _bag(tmp_path)
    (db,) = bag.glob("*.db3")
    with sqlite3.connect(db) as con:
        (tid,) = con.execute("SELECT id FROM topics WHERE name = '/imu'").fetchone()
        ids = [r[0] for r in con.execute("SELECT id FROM messages WHERE topic_id = ?", (tid,))]
        a, b = ids[len(ids) // 3], ids[2 * len(ids) // 3]
        ta, tb = (
            con.execute("SELECT timestamp FROM messages WHERE id = ?", (i,)).fetchone()[0]
            for i in (a, b)
        )
        assert ta < tb
        con.execute("UPDATE messages SET timestamp = ? WHERE id = ?", (tb, a))
        con.execute("UPDATE messages SET timestamp = ? WHERE id = ?", (ta, b))
    con.close()
    direct, ref = _read(bag, True, monkeypatch), _read(bag, False, monkeypatch)
    _assert_same(direct, ref)


def test_rows_gone(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = _bag(tmp_path)
    (db,) = bag.glob("*.db3")
    with sqlite3.connect(db) as con:
        con.execute("DELETE FROM messages WHERE id % 7 = 3")
    con.close()
    direct = _read(bag, True, monkeypatch)
    _assert_same(direct, _read(bag, False, monkeypatch))
    assert "lost" in direct.metadata.extra


def test_damaged_storage_reports_as_rosbags(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A storage file cut short: the same error (or log) as rosbags' reader gives."""
    bag = _bag(tmp_path)
    (db,) = bag.glob("*.db3")
    data = db.read_bytes()
    db.write_bytes(data[: len(data) * 2 // 3])

    def outcome(direct: bool) -> str:
        try:
            log = _read(bag, direct, monkeypatch)
        except LogFormatError as err:
            return f"error: {err}"
        return f"log: {len(log['imu'])} {log.metadata.warnings}"

    assert outcome(True) == outcome(False)
