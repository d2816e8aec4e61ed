"""Every writer against every importer that reads it back: a FlightLog round-trips."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flightlog.errors import FlightlogWarning, OutputError
from flightlog.importers import ImportOptions, open_log
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog, LogMetadata, make_stream
from flightlog.writers import write_log
from flightlog.writers._ros_msgs import Serializer, Topic, _imu_blob
from flightlog.writers.csv import CsvWriter
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter, Ros2BagWriter

START_NS = 1_700_000_000_123_456_789
OPTS = ImportOptions(progress=False)


def full_log(seed: int = 0) -> FlightLog:
    """A plausible throw with every role, each stream at its own rate and phase."""
    rng = np.random.default_rng(seed)
    base = synthetic_throw(rate=200.0, noise=0.02, seed=seed)
    imu = base[["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]].copy()
    att = base[["t", "q_w", "q_x", "q_y", "q_z"]].iloc[1::2].reset_index(drop=True)
    t_alt = np.arange(0.013, base.t.iloc[-1], 1 / 25)
    alt = make_stream(
        t_alt, z=rng.uniform(0.2, 3.0, len(t_alt)), z_dot=rng.normal(0, 1, len(t_alt))
    )
    t_p = np.arange(0.021, base.t.iloc[-1], 0.1)
    qu = rng.normal(size=(len(t_p), 4))
    qu /= np.linalg.norm(qu, axis=1)[:, None]
    pilot = make_stream(
        t_p,
        q_usr_w=qu[:, 0],
        q_usr_x=qu[:, 1],
        q_usr_y=qu[:, 2],
        q_usr_z=qu[:, 3],
        z_usr=rng.uniform(0.5, 1.5, len(t_p)),
    )
    t_c = base.t.to_numpy()[3::4]
    ctl = make_stream(
        t_c,
        gamma_a=rng.uniform(size=len(t_c)),
        gamma_R=rng.uniform(size=len(t_c)),
        tau_x=rng.normal(size=len(t_c)),
        F=rng.uniform(0, 8, len(t_c)),
    )
    truth = make_stream(t_c, x=rng.normal(size=len(t_c)), vz=rng.normal(size=len(t_c)))
    streams = {
        "imu": imu,
        "attitude": att,
        "altitude": alt,
        "pilot": pilot,
        "controller": ctl,
        "truth": truth,
    }
    return FlightLog(streams, LogMetadata(source="", format="memory", start_ns=START_NS))


ROS_WRITERS = {
    "mcap-zstd": (McapWriter(), "log.mcap"),
    "mcap-lz4": (McapWriter(compression="lz4", chunk_size=16 * 1024), "log.mcap"),
    "mcap-none": (McapWriter(compression="none"), "log.mcap"),
    "bag-lz4": (Ros1BagWriter(), "log.bag"),
    "bag-bz2": (Ros1BagWriter(compression="bz2"), "log.bag"),
    "bag-none": (Ros1BagWriter(compression="none"), "log.bag"),
    "ros2-sqlite3": (Ros2BagWriter("sqlite3"), "bag2"),
    "ros2-mcap": (Ros2BagWriter("mcap"), "bag2"),
}
EXPECTED_FORMAT = {"mcap": "mcap", "bag": "ros1bag", "ros2": "ros2bag"}


def assert_same_streams(a: FlightLog, b: FlightLog, tol: float = 1e-9) -> None:
    assert set(a.streams) == set(b.streams)
    for role, df in a.streams.items():
        other = b[role]
        assert list(other.columns) == list(df.columns), role
        assert len(other) == len(df), role
        np.testing.assert_allclose(other.to_numpy(), df.to_numpy(), rtol=0, atol=tol, err_msg=role)


@pytest.mark.parametrize("key", ROS_WRITERS)
def test_ros_writers_round_trip(key: str, tmp_path: Path) -> None:
    writer, name = ROS_WRITERS[key]
    log = full_log()
    out = writer.write(log, tmp_path / name)
    back = open_log(out, OPTS)
    assert back.metadata.format == EXPECTED_FORMAT[key.split("-")[0]]
    assert back.metadata.start_ns == START_NS
    assert_same_streams(log, back)
    assert set(back.metadata.topic_map) == set(log.streams)
    assert back.metadata.topic_map["controller"].startswith("/controller ")
    assert not [w for w in back.metadata.warnings if "could not" in w or "skipped" in w]


@pytest.mark.parametrize("key", ["mcap-zstd", "bag-lz4", "ros2-sqlite3"])
def test_partial_streams_keep_their_columns(key: str, tmp_path: Path) -> None:
    """Altitude without z_dot and a pilot with only z_usr come back without invented columns."""
    writer, name = ROS_WRITERS[key]
    log = full_log(1)
    log.streams["altitude"] = log["altitude"][["t", "z"]]
    log.streams["pilot"] = log["pilot"][["t", "z_usr"]]
    del log.streams["truth"]
    back = open_log(writer.write(log, tmp_path / name), OPTS)
    assert_same_streams(log, back)


def test_imu_only_log_has_no_attitude_after_round_trip(tmp_path: Path) -> None:
    """The IMU's orientation is written as 'none' (covariance[0] = -1) and read as none."""
    log = full_log(2)
    log.streams = {"imu": log["imu"]}
    for writer, name in ROS_WRITERS.values():
        target = tmp_path / type(writer).__name__ / name
        back = open_log(writer.write(log, target) if not target.exists() else target, OPTS)
        assert set(back.streams) == {"imu"}


@pytest.mark.parametrize("ros1", [False, True])
def test_vectorised_imu_encoder_matches_rosbags(ros1: bool) -> None:
    ser = Serializer(ros1=ros1)
    rng = np.random.default_rng(4)
    t_ns = START_NS + np.cumsum(rng.integers(1, 10**8, 50))
    rows = rng.normal(size=(50, 6))
    frame = pd.DataFrame(
        {
            "t": np.zeros(50),
            **{
                c: rows[:, i]
                for i, c in enumerate(["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"])
            },
        }
    )
    fast = _imu_blob(t_ns, rows, 0, ros1, b"base_link")
    T = ser.T
    for i in range(50):
        sec, nsec = divmod(int(t_ns[i]), 10**9)
        stamp = T["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        hdr = (
            T["std_msgs/msg/Header"](seq=i, stamp=stamp, frame_id="base_link")
            if ros1
            else T["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link")
        )
        vec = T["geometry_msgs/msg/Vector3"]
        cov = np.zeros(9)
        ocov = cov.copy()
        ocov[0] = -1.0
        msg = T["sensor_msgs/msg/Imu"](
            header=hdr,
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=0.0),
            orientation_covariance=ocov,
            angular_velocity=vec(x=rows[i, 3], y=rows[i, 4], z=rows[i, 5]),
            angular_velocity_covariance=cov,
            linear_acceleration=vec(x=rows[i, 0], y=rows[i, 1], z=rows[i, 2]),
            linear_acceleration_covariance=cov,
        )
        ref = ser.store.serialize_ros1 if ros1 else ser.store.serialize_cdr
        assert fast[i] == bytes(ref(msg, "sensor_msgs/msg/Imu"))
    assert len(list(ser.payloads(Topic("/imu", "sensor_msgs/msg/Imu", "imu", t_ns, frame)))) == 50


def test_mcap_has_many_chunks_and_reads_with_the_stock_decoder(tmp_path: Path) -> None:
    """Interop: mcap's own reader and mcap-ros2-support's decoder read our file."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    log = full_log()
    out = McapWriter().write(log, tmp_path / "x.mcap")
    with out.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and len(summary.chunk_indexes) >= 5
        acc_z = [
            m.linear_acceleration.z for _, ch, _, m in reader.iter_decoded_messages(topics=["/imu"])
        ]
    np.testing.assert_array_equal(acc_z, log["imu"]["acc_z"].to_numpy())


def test_csv_wide_table_by_hand(tmp_path: Path) -> None:
    """Six IMU rows; every other stream's latest value at or before each row, worked by hand."""
    a, b, c = (1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.5, 0.5, 0.5, 0.5)
    t = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    imu = make_stream(
        t, acc_x=[1, 2, 3, 4, 5, 6], acc_y=np.zeros(6), acc_z=9.81 * np.ones(6),
        gyro_x=[0.1, 0.2, 0.3, 0.4, 0.5, 0.6], gyro_y=np.zeros(6), gyro_z=np.zeros(6),
    )  # fmt: skip
    qs = np.array([a, b, c])
    att = make_stream([0.05, 0.2, 0.45], q_w=qs[:, 0], q_x=qs[:, 1], q_y=qs[:, 2], q_z=qs[:, 3])
    alt = make_stream([0.1, 0.35], z=[1.0, 2.0], z_dot=[0.5, -0.5])
    pilot = make_stream([0.25], z_usr=[0.7])  # z_usr only: no q_usr columns are invented
    ctl = make_stream([0.0, 0.3], gamma_a=[0.1, 0.9])
    streams = {"imu": imu, "attitude": att, "altitude": alt, "pilot": pilot, "controller": ctl}
    out = CsvWriter().write(FlightLog(streams, LogMetadata(format="memory")), tmp_path / "x.csv")
    n = np.nan
    want = pd.DataFrame(
        [  # t, acc, gyro | q_w q_x q_y q_z | z z_dot | z_usr | gamma_a
            [0.0, 1, 0, 9.81, 0.1, 0, 0, n, n, n, n, n, n, n, 0.1],  # nothing yet but ctl
            [0.1, 2, 0, 9.81, 0.2, 0, 0, *a, 1.0, 0.5, n, 0.1],  # att 0.05, alt 0.1 (same t)
            [0.2, 3, 0, 9.81, 0.3, 0, 0, *b, 1.0, 0.5, n, 0.1],  # att 0.2 (same t)
            [0.3, 4, 0, 9.81, 0.4, 0, 0, *b, 1.0, 0.5, 0.7, 0.9],  # pilot 0.25, ctl 0.3
            [0.4, 5, 0, 9.81, 0.5, 0, 0, *b, 2.0, -0.5, 0.7, 0.9],  # alt 0.35
            [0.5, 6, 0, 9.81, 0.6, 0, 0, *c, 2.0, -0.5, 0.7, 0.9],  # att 0.45
        ],
        columns=["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z",
                 "q_w", "q_x", "q_y", "q_z", "z", "z_dot", "z_usr", "gamma_a"],
    ).astype(np.float64)  # fmt: skip
    pd.testing.assert_frame_equal(pd.read_csv(out), want)
    back = open_log(out, OPTS)
    assert back["attitude"]["t"].tolist() == [0.1, 0.2, 0.3, 0.4, 0.5]  # leading NaN row dropped
    assert back["altitude"]["z"].tolist() == [1.0, 1.0, 1.0, 2.0, 2.0]
    assert back["pilot"]["t"].tolist() == [0.3, 0.4, 0.5] and list(back["pilot"]) == ["t", "z_usr"]
    assert back["controller"]["gamma_a"].tolist() == [0.1, 0.1, 0.1, 0.9, 0.9, 0.9]


def _latest_at_or_before(ticks: np.ndarray, src: pd.DataFrame) -> pd.DataFrame:
    """``src``'s rows sampled causally at ``ticks`` (NaN before its first sample), by index."""
    idx = np.searchsorted(src["t"].to_numpy(), ticks, side="right") - 1
    vals = src.drop(columns="t").to_numpy(dtype=np.float64)[np.maximum(idx, 0)]
    vals[idx < 0] = np.nan
    out = pd.DataFrame(vals, columns=[c for c in src.columns if c != "t"])
    out.insert(0, "t", ticks)
    return out


def test_csv_round_trip_is_the_causal_wide_table(tmp_path: Path) -> None:
    log = full_log()
    with pytest.warns(FlightlogWarning) as rec:
        out = CsvWriter().write(log, tmp_path / "x.csv")
    notes = " ".join(str(r.message) for r in rec)
    assert "truth" in notes and "absolute start" in notes and "clash" not in notes
    back = open_log(out, OPTS)
    pd.testing.assert_frame_equal(back["imu"], log["imu"].reset_index(drop=True))  # bit for bit
    ticks = log["imu"]["t"].to_numpy()
    for role in ("attitude", "altitude", "pilot", "controller"):
        expect = _latest_at_or_before(ticks, log[role])
        if role != "controller":  # the importer drops rows before the stream's first sample
            expect = expect[expect.drop(columns="t").notna().any(axis=1)]
        got = back[role]
        assert list(got.columns) == list(expect.columns), role
        np.testing.assert_array_equal(got.to_numpy(), expect.to_numpy(), err_msg=role)


def test_csv_writer_needs_imu(tmp_path: Path) -> None:
    log = full_log()
    del log.streams["imu"]
    with pytest.raises(OutputError, match="imu"):
        CsvWriter().write(log, tmp_path / "x.csv")


def test_writers_refuse_their_input(tmp_path: Path) -> None:
    src = McapWriter().write(full_log(), tmp_path / "in.mcap")
    log = open_log(src, OPTS)
    before = src.read_bytes()
    for fmt in ("mcap", "csv"):
        with pytest.raises(OutputError, match="refusing"), warnings.catch_warnings():
            warnings.simplefilter("ignore", FlightlogWarning)
            write_log(log, src, fmt)
    assert src.read_bytes() == before


def test_failed_write_leaves_nothing_behind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Atomic: an error half way through leaves neither the output nor a temporary file."""

    def boom(self: Serializer, topic: Topic) -> object:
        yield b"\x00"
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(Serializer, "payloads", boom)
    for writer, name in (
        ROS_WRITERS["mcap-zstd"],
        ROS_WRITERS["bag-lz4"],
        ROS_WRITERS["ros2-sqlite3"],
    ):
        with pytest.raises(RuntimeError, match="disk on fire"):
            writer.write(full_log(), tmp_path / name)
    assert list(tmp_path.iterdir()) == []


def test_ros2_writer_refuses_a_non_empty_directory_unless_forced(tmp_path: Path) -> None:
    target = tmp_path / "bag2"
    target.mkdir()
    (target / "keep.txt").write_text("mine")
    with pytest.raises(OutputError, match="not empty"):
        Ros2BagWriter().write(full_log(), target)
    assert (target / "keep.txt").read_text() == "mine"
    with pytest.raises(OutputError, match="flightlog did not write"):
        Ros2BagWriter(force=True).write(full_log(), target)  # never someone else's folder
    assert [p.name for p in target.iterdir()] == ["keep.txt"]
    (target / "keep.txt").unlink()
    Ros2BagWriter().write(full_log(), target)
    Ros2BagWriter(force=True).write(full_log(), target)  # a bag flightlog wrote: replaced
    assert sorted(p.name for p in target.iterdir()) == ["bag2.db3", "metadata.yaml"]
    assert [p.name for p in tmp_path.iterdir()] == ["bag2"]


def test_times_before_the_epoch_are_refused(tmp_path: Path) -> None:
    log = full_log()
    log.metadata.start_ns = 0
    log.streams["imu"] = log["imu"].assign(t=log["imu"]["t"] - 1.0)
    with pytest.raises(OutputError, match="epoch"):
        McapWriter().write(log, tmp_path / "x.mcap")
