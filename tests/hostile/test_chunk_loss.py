"""Issue 12, class 4: loss inside a chunk is never silent; what is intact is read.

Each case damages one chunk of a good file (a record length, an opcode, the compressed
bytes) or removes stored messages, runs ``flightlog info --json`` in a fresh interpreter,
and checks the numbers of the warning against what the file declares (its statistics
record, message indexes, the bag index, ``metadata.yaml``), counted independently with
the format's own library on the intact file, and against what that library itself reads
of the damaged one.
"""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import pytest

from tests.hostile import damage as D

K, M = 3, 40
"""The damaged chunk, and the message within it whose record is broken."""


@pytest.fixture(scope="module")
def good_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from flightlog.writers.mcap import McapWriter

    return McapWriter().write(D.throw_log(), tmp_path_factory.mktemp("good") / "good.mcap")


def _topic_of_message(path: Path, k: int, m: int) -> str:
    """Topic of the m-th message of chunk k, by mcap's own chunk parser."""
    from mcap.stream_reader import breakup_chunk

    recs = D.mcap_records(path)
    chunk = recs[D.chunks(recs)[k]]
    parts = list(breakup_chunk(chunk))  # type: ignore[arg-type]
    channels = {r.id: r.topic for r in parts if hasattr(r, "topic")}
    for rec in recs:  # channels defined in earlier chunks
        if type(rec).__name__ == "Channel":
            channels.setdefault(rec.id, rec.topic)  # type: ignore[attr-defined]
    msgs = [r for r in parts if type(r).__name__ == "Message"]
    return channels[msgs[m].channel_id]  # type: ignore[attr-defined]


def _mcap_library_reads(path: Path) -> int:
    """Messages mcap's own stream reader yields from a damaged file before it stops."""
    from mcap.stream_reader import StreamReader

    n = 0
    try:
        with path.open("rb") as fh:
            for rec in StreamReader(fh).records:
                n += type(rec).__name__ == "Message"
    except Exception:  # where the library gives up is part of what is measured
        pass
    return n


def _bad_length(data: bytearray) -> None:
    off = D.nth_message(bytes(data), M)
    struct.pack_into("<Q", data, off + 1, 2**40)


def _bad_opcode(data: bytearray) -> None:
    data[D.nth_message(bytes(data), M)] = 0x42


@pytest.mark.parametrize("edit", [_bad_length, _bad_opcode], ids=["record-length", "opcode"])
def test_a_bad_record_inside_a_chunk_costs_one_message(
    good_mcap: Path, tmp_path: Path, edit: object
) -> None:
    """The messages after the broken record are read at the offsets the chunk's message
    index gives; exactly the broken one is lost, and the warning says which."""
    bad = D.edit_chunk(good_mcap, tmp_path / "bad.mcap", K, edit)  # type: ignore[arg-type]
    total = D.topic_counts(good_mcap)
    n = sum(total.values())
    topic = _topic_of_message(good_mcap, K, M)
    got = D.info_json(bad, tmp_path)
    role = topic.strip("/")
    assert got["counts"][role] == total[topic] - 1
    w = got["warnings"][0]
    assert f"lost 1 of {n} messages (exact, from the file's statistics record: " in w
    assert f"{topic} {total[topic] - 1} of {total[topic]}" in w
    assert got["extra"]["lost"]["messages_lost"] == 1
    # mcap's own stream reader gives up the rest of the chunk at a bad length, and skips an
    # unknown opcode as we do: it never reads more than we do
    assert _mcap_library_reads(bad) <= sum(got["counts"].values()) == n - 1


def test_without_message_indexes_the_rest_of_the_chunk_is_counted(
    good_mcap: Path, tmp_path: Path
) -> None:
    """No message index to resynchronise on: the rest of the chunk is lost, and the count
    (from the statistics record) is exactly the messages from the broken one to the end."""
    from mcap.stream_reader import breakup_chunk

    bad = D.edit_chunk(good_mcap, tmp_path / "bad.mcap", K, _bad_length, keep_index=False)
    total = D.topic_counts(good_mcap)
    recs = D.mcap_records(good_mcap)
    msgs = [r for r in breakup_chunk(recs[D.chunks(recs)[K]]) if type(r).__name__ == "Message"]  # type: ignore[arg-type]
    gone = len(msgs) - M
    got = D.info_json(bad, tmp_path)
    assert sum(got["counts"].values()) == sum(total.values()) - gone
    w = got["warnings"][0]
    assert f"lost {gone} of {sum(total.values())} messages (exact" in w
    assert f"{M} messages salvaged from it" in w
    assert got["extra"]["lost"]["messages_lost"] == gone


def test_statistics_declaring_more_than_the_file_holds(good_mcap: Path, tmp_path: Path) -> None:
    """A file whose records are intact but whose statistics count more: named, with numbers."""
    from mcap.records import Statistics

    recs = D.mcap_records(good_mcap)
    for i, r in enumerate(recs):
        if isinstance(r, Statistics):
            counts = {c: n + 25 for c, n in r.channel_message_counts.items()}
            recs[i] = Statistics(**{**r.__dict__, "channel_message_counts": counts})
    bad = D.write_mcap(recs, tmp_path / "bad.mcap")
    total = D.topic_counts(good_mcap)
    got = D.info_json(bad, tmp_path)
    assert got["counts"] == {"imu": total["/imu"], "attitude": total["/attitude"]}
    w = " ".join(got["warnings"])
    assert f"/imu {total['/imu']} of {total['/imu'] + 25}" in w
    assert f"/attitude {total['/attitude']} of {total['/attitude'] + 25}" in w


@pytest.mark.parametrize(("compression", "at"), [("bz2", None), ("lz4", 4)])
def test_one_corrupt_bag_chunk_costs_only_that_chunk(
    tmp_path: Path, compression: str, at: int | None
) -> None:
    """rosbags cannot read the bag at all; every other chunk is recovered, and the loss is
    exact per topic from the bag's own index."""
    from rosbags.rosbag1 import Reader

    from flightlog.writers.rosbag import Ros1BagWriter

    good = Ros1BagWriter(compression=compression, chunk_size=16 << 10).write(
        D.throw_log(), tmp_path / "good.bag"
    )
    infos = D.bag_chunk_infos(good)
    pos, lost = infos[K]
    bad = D.corrupt_bag_chunk(good, tmp_path / "bad.bag", pos, at)
    with pytest.raises(Exception), Reader(bad) as r:  # noqa: B017
        for _ in r.messages():
            pass
    declared: dict[str, int] = {}
    for _, c in infos:
        for t, n in c.items():
            declared[t] = declared.get(t, 0) + n
    got = D.info_json(bad, tmp_path)
    for topic, n in declared.items():
        assert got["counts"][topic.strip("/")] == n - lost.get(topic, 0)
    w = got["warnings"][0]
    assert w.startswith("damaged ROS 1 bag, read front to back")
    assert f"chunk at byte {pos}: chunk could not be decompressed" in w
    total = sum(declared.values())
    assert f"recovered {total - sum(lost.values())} of {total} messages" in w
    for topic, n in declared.items():
        assert f"{topic} {n - lost.get(topic, 0)} of {n}" in w


def test_a_bad_record_inside_a_bag_chunk_costs_one_message(tmp_path: Path) -> None:
    """An uncompressed chunk whose 20th record has a huge length: the chunk's index data
    gives the offsets of the messages after it."""
    from flightlog.writers.rosbag import Ros1BagWriter

    good = Ros1BagWriter(compression="none", chunk_size=16 << 10).write(
        D.throw_log(), tmp_path / "good.bag"
    )
    infos = D.bag_chunk_infos(good)
    bad = D.bad_length_in_bag_chunk(good, tmp_path / "bad.bag", infos[K][0], 20)
    total = sum(sum(c.values()) for _, c in infos)
    got = D.info_json(bad, tmp_path)
    assert sum(got["counts"].values()) == total - 1
    assert f"recovered {total - 1} of {total} messages" in got["warnings"][0]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_with_fewer_messages_than_metadata_yaml(tmp_path: Path, storage: str) -> None:
    from flightlog.writers.rosbag import Ros2BagWriter

    log = D.throw_log()
    good = Ros2BagWriter(storage).write(log, tmp_path / "good")
    bag = tmp_path / "bag"
    shutil.copytree(good, bag)
    D.set_yaml_count(bag, "/imu", str(len(log["imu"]) + 100))
    got = D.info_json(bag, tmp_path)
    assert got["counts"]["imu"] == len(log["imu"])
    w = got["warnings"][0]
    assert "100 message(s) fewer than metadata.yaml declares were read" in w
    assert f"/imu {len(log['imu'])} of {len(log['imu']) + 100}" in w


def test_rows_gone_from_a_sqlite_bag(tmp_path: Path) -> None:
    """Rows deleted from the storage (as a crash or a bad sector leaves it): rosbags reads the
    rest without a word; the count in metadata.yaml says what is missing."""
    from rosbags.highlevel import AnyReader

    from flightlog.writers.rosbag import Ros2BagWriter

    log = D.throw_log()
    bag = Ros2BagWriter("sqlite3").write(log, tmp_path / "bag")
    D.delete_rows(bag, "/imu", 100)
    with AnyReader([bag]) as r:
        imu = [c for c in r.connections if c.topic == "/imu"]
        by_rosbags = sum(1 for _ in r.messages(connections=imu))
    got = D.info_json(bag, tmp_path)
    assert got["counts"]["imu"] == by_rosbags == len(log["imu"]) - 100
    assert f"/imu {by_rosbags} of {len(log['imu'])}" in got["warnings"][0]
