"""Damaged files: truncated and corrupted MCAP, truncated ROS 1 bags.

What was recovered is checked against an independent reading of the intact
file (mcap's own Chunk parser, rosbags' chunk index), not against our scanner.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from flightlog.errors import LogFormatError
from flightlog.importers import ImportOptions, open_log
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogMetadata
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter

OPTS = ImportOptions(progress=False)
START = 1_650_000_000_000_000_000


def throw_log() -> FlightLog:
    df = synthetic_throw(rate=400.0, noise=0.02, seed=3)
    imu = df[["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]]
    att = df[["t", "q_w", "q_x", "q_y", "q_z"]].iloc[::4].reset_index(drop=True)
    return FlightLog({"imu": imu, "attitude": att}, LogMetadata(start_ns=START))


def intact_chunks(path: Path) -> list[tuple[int, int, list[Message]]]:
    """(start offset, end offset, messages) of every chunk, by mcap's own reader."""
    out = []
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
        assert summary is not None
        for ci in summary.chunk_indexes:
            fh.seek(ci.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(fh))
            msgs = [r for r in breakup_chunk(chunk) if isinstance(r, Message)]
            out.append((ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length, msgs))
    return out


def test_truncated_mcap_keeps_every_intact_chunk_and_counts_the_loss(tmp_path: Path) -> None:
    src = McapWriter().write(throw_log(), tmp_path / "full.mcap")
    chunks = intact_chunks(src)
    assert len(chunks) > 10
    cut = (chunks[len(chunks) // 2][0] + chunks[len(chunks) // 2][1]) // 2  # inside a chunk
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(src.read_bytes()[:cut])
    kept = [m for start, end, msgs in chunks if end <= cut for m in msgs]
    total = sum(len(m) for *_, m in chunks)
    log = open_log(bad, OPTS)
    assert len(log["imu"]) + len(log["attitude"]) == len(kept)
    full = open_log(src, OPTS)
    n_imu = len(log["imu"])
    np.testing.assert_array_equal(log["imu"].to_numpy(), full["imu"].iloc[:n_imu].to_numpy())
    lost = log.metadata.extra["lost"]
    assert lost["exact"] and lost["messages_lost"] == total - len(kept)
    gone = [m for start, end, msgs in chunks if end > cut for m in msgs]
    assert lost["lost_from_ns"] == min(m.log_time for m in gone)  # the cut chunk's header start
    assert lost["lost_to_ns"] == max(m.log_time for *_, ms in chunks for m in ms)
    w = log.metadata.warnings[0]
    assert (
        w.startswith("truncated MCAP")
        and f"lost {total - len(kept)} of {total} messages (exact" in w
    )
    t_from = (lost["lost_from_ns"] - log.metadata.start_ns) * 1e-9
    t_to = (lost["lost_to_ns"] - log.metadata.start_ns) * 1e-9
    assert f"lost log time t = {t_from:.3f} s to {t_to:.3f} s" in w
    assert f"chunk at byte {chunks[len(chunks) // 2][0]}: the file ends inside this chunk" in w


def test_truncated_foreign_mcap_estimates_from_the_chunk_header(tmp_path: Path) -> None:
    """No flightlog metadata, no statistics: the loss is estimated, and said to be."""
    from mcap_ros2.writer import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    src = tmp_path / "foreign.mcap"
    log = throw_log()
    imu = log["imu"].to_numpy()
    with src.open("wb") as fh:
        w = Writer(fh, chunk_size=32 * 1024)
        schema = w.register_msgdef(
            "sensor_msgs/msg/Imu", store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)[0]
        )
        for row in imu:
            ns = START + round(row[0] * 1e9)
            stamp = {"sec": ns // 10**9, "nanosec": ns % 10**9}
            w.write_message(
                "/imu",
                schema,
                {
                    "header": {"stamp": stamp, "frame_id": "b"},
                    "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                    "orientation_covariance": [0.0] * 9,
                    "angular_velocity": dict(zip("xyz", row[4:7], strict=True)),
                    "angular_velocity_covariance": [0.0] * 9,
                    "linear_acceleration": dict(zip("xyz", row[1:4], strict=True)),
                    "linear_acceleration_covariance": [0.0] * 9,
                },
                log_time=ns,
                publish_time=ns,
            )
        w.finish()
    chunks = intact_chunks(src)
    last_start, last_end, last_msgs = chunks[-1]
    cut = last_start + (last_end - last_start) // 2
    bad = tmp_path / "cut.mcap"
    bad.write_bytes(src.read_bytes()[:cut])
    got = open_log(bad, OPTS)
    np.testing.assert_array_equal(
        got["imu"]["acc_x"].to_numpy(), imu[: len(imu) - len(last_msgs), 1]
    )
    lost = got.metadata.extra["lost"]
    assert not lost["exact"]
    assert lost["messages_lost"] == pytest.approx(len(last_msgs), rel=0.05)
    assert re.search(
        r"lost about \d+ messages in the damaged chunk\(s\) \(estimated", got.metadata.warnings[0]
    )
    assert lost["lost_to_ns"] == last_msgs[-1].log_time  # from the cut chunk's header


def test_corrupt_chunk_is_skipped_and_the_rest_read(tmp_path: Path) -> None:
    src = McapWriter().write(throw_log(), tmp_path / "full.mcap")
    chunks = intact_chunks(src)
    k = 4
    data = bytearray(src.read_bytes())
    _, end, msgs = chunks[k]
    for i in range(end - 64, end - 32):
        data[i] ^= 0x5A  # inside the compressed records: decompression or CRC fails
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    log = open_log(bad, OPTS)
    total = sum(len(m) for *_, m in chunks)
    lost = log.metadata.extra["lost"]
    assert not lost["truncated"] and lost["exact"] and lost["messages_lost"] == len(msgs)
    assert len(log["imu"]) + len(log["attitude"]) == total - len(msgs)
    assert log.metadata.warnings[0].startswith("damaged MCAP; chunk at byte")
    assert log["imu"]["t"].iloc[-1] == pytest.approx(throw_log()["imu"]["t"].iloc[-1], abs=1e-9)


def test_mcap_cut_before_any_message(tmp_path: Path) -> None:
    src = McapWriter().write(throw_log(), tmp_path / "full.mcap")
    bad = tmp_path / "stub.mcap"
    bad.write_bytes(src.read_bytes()[:40])
    with pytest.raises(
        LogFormatError, match=r"stub.mcap: truncated MCAP: the file ends at byte 40"
    ):
        open_log(bad, OPTS)


@pytest.mark.parametrize("compression", ["lz4", "bz2", "none"])
def test_truncated_ros1_bag_is_salvaged(tmp_path: Path, compression: str) -> None:
    from rosbags.rosbag1 import Reader

    src = Ros1BagWriter(compression=compression, chunk_size=16 * 1024).write(
        throw_log(), tmp_path / "full.bag"
    )
    with Reader(src) as r:
        infos = sorted(r.chunk_infos, key=lambda c: c.pos)
    k = len(infos) // 2
    cut = infos[k].pos + 100
    bad = tmp_path / "cut.bag"
    bad.write_bytes(src.read_bytes()[:cut])
    kept = sum(sum(ci.connection_counts.values()) for ci in infos[:k])
    log = open_log(bad, OPTS)
    n = len(log["imu"]) + len(log["attitude"])
    assert n >= kept
    if compression != "none":
        assert n == kept  # a compressed chunk cut after 100 bytes yields nothing more
    full = open_log(src, OPTS)
    np.testing.assert_array_equal(
        log["imu"].to_numpy(), full["imu"].iloc[: len(log["imu"])].to_numpy()
    )
    w = log.metadata.warnings[0]
    assert (
        w.startswith("truncated ROS 1 bag (no index)")
        and f"{kept} messages in {k} intact chunks" in w
    )
    assert f"lost {len(infos) - k} of {len(infos)} chunks (per the bag header)" in w
    lost = log.metadata.extra["lost"]
    true_lost = sum(sum(ci.connection_counts.values()) for ci in infos) - n
    assert lost["messages_lost"] == pytest.approx(true_lost, rel=0.15)


def test_ardrone_bag_truncated(real_logs: Path, tmp_path: Path) -> None:
    from rosbags.rosbag1 import Reader

    src = real_logs / "ardrone_imu.bag"
    with Reader(src) as r:
        infos = sorted(r.chunk_infos, key=lambda c: c.pos)
        imu_id = next(c.id for c in r.connections if c.topic == "/ardrone/imu")
    bad = tmp_path / "ardrone_cut.bag"
    bad.write_bytes(src.read_bytes()[: infos[2].pos + 50_000])
    log = open_log(bad, OPTS)
    assert (
        len(log["imu"]) == infos[0].connection_counts[imu_id] + infos[1].connection_counts[imu_id]
    )
    assert "lost 2 of 4 chunks" in log.metadata.warnings[0]


def test_bag_cut_inside_the_first_chunk(tmp_path: Path) -> None:
    src = Ros1BagWriter().write(throw_log(), tmp_path / "full.bag")
    bad = tmp_path / "stub.bag"
    bad.write_bytes(src.read_bytes()[:5000])
    with pytest.raises(LogFormatError, match=r"stub\.bag: truncated ROS 1 bag: no intact chunk"):
        open_log(bad, OPTS)


class _ForwardOnly(io.RawIOBase):
    """A pipe-like stream: no seek, no tell."""

    def __init__(self, data: bytes) -> None:
        self._b = io.BytesIO(data)

    def readable(self) -> bool:
        return True

    def readinto(self, b: bytearray) -> int:  # type: ignore[override]
        chunk = self._b.read(len(b))
        b[: len(chunk)] = chunk
        return len(chunk)


def test_scan_reads_forward_only(tmp_path: Path) -> None:
    """The scanner never seeks, so it works on pipes and on files whose end is gone."""
    from flightlog.importers.mcap.scan import McapScan

    src = McapWriter().write(throw_log(), tmp_path / "full.mcap")
    data = src.read_bytes()
    seen: list[int] = []
    scan = McapScan(lambda ch, schema: lambda t, payload: seen.append(t))
    report = scan.run(io.BufferedReader(_ForwardOnly(data)), len(data))
    assert report.footer and not report.truncated and not report.lost
    assert len(seen) == sum(len(m) for *_, m in intact_chunks(src)) == report.messages


@pytest.mark.parametrize("compression", ["none", "zstd"])
def test_truncated_ros2_bag_in_mcap_storage(tmp_path: Path, compression: str) -> None:
    """Its storage file goes through the recovering MCAP reader (the mcap-storage fast
    path, which inflates zstd-compressed messages when the bag's metadata says so), and
    ``metadata.yaml``'s counts name what was lost."""
    from flightlog.writers.rosbag import Ros2BagWriter

    log = throw_log()
    bag = Ros2BagWriter("mcap", compression=compression).write(log, tmp_path / "b")
    storage = bag / "b.mcap"
    storage.write_bytes(storage.read_bytes()[: storage.stat().st_size * 2 // 3])
    got = open_log(bag, OPTS)
    assert got.metadata.format == "ros2bag" and got.metadata.source == str(bag)
    assert "fewer than metadata.yaml declares were read" in got.metadata.warnings[0]
    assert got.metadata.warnings[1].startswith("truncated MCAP")
    n = len(got["imu"])
    assert 0 < n < len(log["imu"])
    np.testing.assert_allclose(
        got["imu"].to_numpy(), log["imu"].iloc[:n].to_numpy(), rtol=0, atol=1e-9
    )
