"""Issue 12, class 3: a size or count the file declares is never trusted beyond its real size.

Each case: a good file from flightlog's writers, one declared size or count made huge with
the format's own library, then ``flightlog info`` in a fresh interpreter with a wall clock
and an address-space limit (a runaway inflate or a 2**40-row allocation fails the test).
What must hold: the intact data is read in full, a warning names what was wrong, the input is
unchanged and nothing else appears.
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest
from mcap.records import Chunk

from tests.hostile import damage as D
from tests.hostile.harness import assert_unchanged, run_cli, snapshot

MEMORY = 3 << 30
"""[B] address space of each command: a 4.3 GB inflate or an 8 TiB allocation cannot fit."""
TIMEOUT = 90.0
"""[s] (the good file reads in about a second; 4.3 GB of zstd takes minutes)."""


@pytest.fixture(scope="module")
def good_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from flightlog.writers.mcap import McapWriter

    return McapWriter().write(D.throw_log(), tmp_path_factory.mktemp("good") / "good.mcap")


def info(path: Path, cwd: Path) -> dict:
    return D.info_json(path, cwd, timeout=TIMEOUT, memory=MEMORY)


@pytest.mark.parametrize(
    ("inflates_to", "declared", "says"),
    [
        (2**32, 2**32, "declares 4294967296 uncompressed bytes, more than the"),
        (2**32, 64 << 10, "zstd data inflates past 65536 bytes"),
        (2**32, 0, "zstd data inflates past 0 bytes"),
        (2**32, 2**64 - 1, "declares 18446744073709551615 uncompressed bytes"),
    ],
    ids=["declares-4.3GB", "declares-64KiB", "declares-0", "declares-2^64"],
)
def test_a_zstd_bomb_chunk_is_refused_and_the_rest_read(
    good_mcap: Path, tmp_path: Path, inflates_to: int, declared: int, says: str
) -> None:
    """A chunk of run-length blocks that inflates to 4.3 GB (128 KiB of them) in a file of
    about 350 KiB: refused before or while inflating, never held in memory."""
    k = 2
    like = D.mcap_records(good_mcap)[D.chunks(D.mcap_records(good_mcap))[k]]
    assert isinstance(like, Chunk)
    bad = D.replace_chunk(
        good_mcap, tmp_path / "bomb.mcap", k, D.bomb_chunk(like, inflates_to, declared)
    )
    assert bad.stat().st_size < 512 << 10
    lost = D.chunk_topic_counts(good_mcap, k)
    total = D.topic_counts(good_mcap)
    summary = info(bad, tmp_path)
    got = summary["counts"]
    assert got["imu"] == total["/imu"] - lost["/imu"]
    assert got["attitude"] == total["/attitude"] - lost["/attitude"]
    w = summary["warnings"][0]
    assert says in w
    n = sum(lost.values())
    assert f"lost {n} of {sum(total.values())} messages (exact, from the file's statistics" in w


def test_the_only_chunk_a_bomb_is_one_clean_line(tmp_path: Path) -> None:
    from flightlog.writers.mcap import McapWriter

    log = D.throw_log(rate=50.0)
    good = McapWriter(chunk_size=16 << 20).write(log, tmp_path / "one.mcap")
    recs = D.mcap_records(good)
    assert len(D.chunks(recs)) == 1
    like = recs[D.chunks(recs)[0]]
    assert isinstance(like, Chunk)
    bad = D.replace_chunk(good, tmp_path / "bomb.mcap", 0, D.bomb_chunk(like, 2**32, 2**32))
    before = snapshot(tmp_path)
    result = run_cli(["info", str(bad)], cwd=tmp_path, timeout=TIMEOUT, memory=MEMORY)
    from tests.hostile.harness import assert_clean_failure

    assert_clean_failure(result, names=bad, reason="no IMU stream")
    assert_unchanged(tmp_path, before)


@pytest.mark.parametrize("per_channel", [2**40, 2**64 - 1, None], ids=["2^40", "2^64-1", "total"])
def test_statistics_claiming_2_to_the_40_messages(
    good_mcap: Path, tmp_path: Path, per_channel: int | None
) -> None:
    """Per-channel counts preallocate the arrays; a damaged 2**40 would ask numpy for TiB."""
    bad = D.with_statistics(good_mcap, tmp_path / "stats.mcap", 2**40, per_channel)
    summary = info(bad, tmp_path)
    total = D.topic_counts(good_mcap)
    assert summary["counts"] == {"imu": total["/imu"], "attitude": total["/attitude"]}
    w = " ".join(summary["warnings"])
    if per_channel is not None:
        assert f"/imu {per_channel}" in w and "a damaged count, ignored" in w
    assert f"declares {2**40} messages in all, more than a file of" in w
    assert f"all {sum(total.values())} messages recovered" in w


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("topic", ["/imu", None], ids=["topic", "bag-total"])
def test_metadata_yaml_claiming_2_to_the_40_messages(
    tmp_path: Path, storage: str, topic: str | None
) -> None:
    from flightlog.writers.rosbag import Ros2BagWriter

    log = D.throw_log()
    bag = Ros2BagWriter(storage).write(log, tmp_path / "bag")
    D.set_yaml_count(bag, topic, str(2**40))
    summary = info(bag, tmp_path)
    assert summary["counts"] == {"imu": len(log["imu"]), "attitude": len(log["attitude"])}
    if topic is not None:
        w = summary["warnings"][0]
        assert "metadata.yaml declares more messages than a file of" in w
        assert f"/imu {2**40}" in w


def test_a_bag_index_claiming_4_billion_messages(tmp_path: Path) -> None:
    """The count of the first index-data record (the per-chunk message list rosbags reads)
    set to 2**32 - 1: rosbags trips on it, the bag is read front to back, nothing is lost."""
    from flightlog.writers.rosbag import Ros1BagWriter

    log = D.throw_log()
    good = Ros1BagWriter().write(log, tmp_path / "good.bag")
    buf = bytearray(good.read_bytes())
    pos = 13
    while True:  # the first index-data record (op 0x04), after the first chunk
        hl, data, dl = D.bag_record(bytes(buf), pos)
        header = bytes(buf[pos + 4 : pos + 4 + hl])
        if b"op=\x04" in header:
            break
        pos = data + dl
    at = pos + 4 + header.index(b"count=") + len(b"count=")
    struct.pack_into("<I", buf, at, 2**32 - 1)
    bad = tmp_path / "bad.bag"
    bad.write_bytes(bytes(buf))
    summary = info(bad, tmp_path)
    assert summary["counts"] == {"imu": len(log["imu"]), "attitude": len(log["attitude"])}
    w = summary["warnings"][0]
    total = len(log["imu"]) + len(log["attitude"])
    assert w.startswith("damaged ROS 1 bag, read front to back (rosbags: ")
    assert f"recovered {total} of {total} messages" in w
