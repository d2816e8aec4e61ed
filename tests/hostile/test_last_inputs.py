"""Issue 26: the last bad inputs a generator of damaged files found on main.

Each case runs the real command in a fresh interpreter and checks the promise of
:mod:`tests.hostile.harness`: one line on stderr naming the file and the reason, exit 2,
no traceback, nothing written (not even half an output).  Where a file can be read (a
``.db3`` without its ``metadata.yaml``, a ROS 1 bag with one corrupt chunk), what is read
is checked against the format's own library on the intact file.
"""

from __future__ import annotations

import json
import re
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.hostile import damage as D
from tests.hostile.harness import assert_clean_failure, assert_unchanged, run_cli, snapshot

IMU = (
    'acc = { columns = ["acc_x", "acc_y", "acc_z"], unit = "m/s^2" }\n'
    'gyro = { columns = ["gyro_x", "gyro_y", "gyro_z"], unit = "rad/s" }\n'
)


def _fails_cleanly(args: list[str], cwd: Path, names: Path, reason: str) -> None:
    before = snapshot(cwd)
    result = run_cli(args, cwd=cwd)
    assert result.code == 2, result.stderr
    assert_clean_failure(result, names=names, reason=reason)
    assert "np." not in result.stderr and "array(" not in result.stderr
    assert_unchanged(cwd, before)


# ---- a CSV column map with a bad offset or delimiter ----------------------------------------

MAP_CASES = [
    ('[time]\ncolumn = "stamp"\noffset = "abc"\n[imu]\n', "time.offset must be a number"),
    ('[time]\ncolumn = "stamp"\noffset = inf\n[imu]\n', "time.offset must be finite, got inf"),
    ('[time]\ncolumn = "stamp"\n[imu]\ntime = { offset = nan }\n', "imu.time.offset must be"),
    ('[time]\ncolumn = "stamp"\n[imu]\ndelimiter = ""\n', "imu.delimiter must be one character"),
    ('[time]\ncolumn = "stamp"\n[imu]\ndelimiter = "[;,]+"\n', "got '[;,]+'"),
    ('[time]\ncolumn = "stamp"\n[imu]\ndelimiter = "(;"\n', "imu.delimiter must be one"),
    ('[time]\ncolumn = "stamp"\n[imu]\ndelimiter = 3\n', "imu.delimiter must be one"),
    ('[time]\ncolumn = "stamp"\n[imu]\ndelimiter = \'"\'\n', "not a quote"),
]


@pytest.mark.parametrize(("text", "says"), MAP_CASES, ids=[c[1][:28] for c in MAP_CASES])
def test_a_bad_offset_or_delimiter_in_a_column_map(tmp_path: Path, text: str, says: str) -> None:
    log = tmp_path / "m.csv"
    D.canonical_table(rate=200.0).rename(columns={"t": "stamp"}).to_csv(log, index=False)
    cmap = tmp_path / "map.toml"
    cmap.write_text(text + IMU)
    _fails_cleanly(["info", str(log), "--mapping", str(cmap)], tmp_path, cmap, says)


def test_a_one_character_delimiter_still_reads(tmp_path: Path) -> None:
    """The check refuses only what pandas would take as a regular expression."""
    table = D.canonical_table(rate=200.0).rename(columns={"t": "stamp"})
    log = tmp_path / "m.csv"
    table.to_csv(log, index=False)
    cmap = tmp_path / "map.toml"
    cmap.write_text('[time]\ncolumn = "stamp"\noffset = 2\n[imu]\ndelimiter = ","\n' + IMU)
    result = run_cli(["info", str(log), "--mapping", str(cmap), "--json"], cwd=tmp_path)
    assert result.code == 0, result.stderr
    got = json.loads(result.stdout)
    imu = next(s for s in got["streams"] if s["role"] == "imu")
    assert imu["count"] == len(table)
    assert "imu: time column 'stamp' [s] -> s, offset +2 s" in got["conversions"]


# ---- sweep --resume of a damaged output folder ---------------------------------------------


def _sweep_folder(tmp_path: Path) -> tuple[Path, Path]:
    """A sweep file and the folder of a first run of it, as a run that was stopped left it
    (sweep.json with the sweep's digest, the marker, two finished chunks)."""
    from flightlog.fileio import MARKER, MARKER_TEXT
    from flightlog.sweep.load import load_spec
    from flightlog.sweep.runner import chunk_path

    sweep = tmp_path / "s.toml"
    sweep.write_text("throws = 8\nchunk = 2\nduration = 3.0\n")
    spec = load_spec(sweep)
    out = tmp_path / "sw"
    (out / "chunks").mkdir(parents=True)
    (out / MARKER).write_text(MARKER_TEXT)
    (out / "sweep.json").write_text(
        json.dumps({"digest": spec.digest(), "throws": 8, "sweep_file": spec.source_text})
    )
    for k in (0, 1):
        pd.DataFrame({"throw": [2 * k, 2 * k + 1], "x": [0.5, 1.5]}).to_parquet(
            chunk_path(out, k), index=False
        )
    return sweep, out


def test_resume_with_a_truncated_sweep_json(tmp_path: Path) -> None:
    sweep, out = _sweep_folder(tmp_path)
    meta = out / "sweep.json"
    meta.write_bytes(meta.read_bytes()[:25])
    args = ["sweep", str(sweep), "--out", str(out), "--resume", "--workers", "1"]
    _fails_cleanly(args, tmp_path, meta, "cannot resume: not a readable sweep record")


@pytest.mark.parametrize("keep", [0, 40, -9], ids=["empty", "cut-short", "no-footer"])
def test_resume_with_a_chunk_cut_short(tmp_path: Path, keep: int) -> None:
    import pyarrow as pa

    sweep, out = _sweep_folder(tmp_path)
    chunk = out / "chunks" / "chunk-00001.parquet"
    data = chunk.read_bytes()
    chunk.write_bytes(data[:keep] if keep >= 0 else data[:keep] + b"PAR1")
    with pytest.raises((pa.ArrowInvalid, OSError)):  # what main showed as a traceback
        pd.read_parquet(chunk)
    args = ["sweep", str(sweep), "--out", str(out), "--resume", "--workers", "1"]
    _fails_cleanly(args, tmp_path, chunk, "cannot resume: a damaged chunk")


# ---- errors of the numerics, named with the file -------------------------------------------


def _rewrite_log_times(good: Path, dst: Path, new_time: object) -> Path:
    """``good`` with every message's log (and publish) time replaced, by mcap's own
    reader and writer (schemas, channels and payloads as they were)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    with good.open("rb") as fh, dst.open("wb") as out:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        w = Writer(out)
        w.start(profile="ros2")
        schemas = {
            sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()
        }
        channels = {
            cid: w.register_channel(c.topic, c.message_encoding, schemas.get(c.schema_id, 0))
            for cid, c in summary.channels.items()
        }
        for _, ch, msg in reader.iter_messages(log_time_order=False):
            t = new_time(msg.log_time)  # type: ignore[operator]
            w.add_message(channels[ch.id], t, msg.data, t, msg.sequence)
        w.finish()
    return dst


@pytest.fixture(scope="module")
def good_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from flightlog.writers.mcap import McapWriter

    return McapWriter().write(D.throw_log(), tmp_path_factory.mktemp("good") / "good.mcap")


@pytest.mark.parametrize(
    "new_time",
    [lambda t: 0, lambda t: t - t % 20_000_000],
    ids=["all-zero", "repeating"],
)
def test_an_mcap_whose_log_times_do_not_increase(
    good_mcap: Path, tmp_path: Path, new_time: object
) -> None:
    bad = _rewrite_log_times(good_mcap, tmp_path / "bad times.mcap", new_time)
    args = ["replay", str(bad), "--time-source", "log", "--report", str(tmp_path / "rep")]
    _fails_cleanly(args, tmp_path, bad, "cannot be replayed: input 't' at sample")


@pytest.mark.parametrize("rows", [1, 2])
def test_a_one_or_two_row_csv_flown_closed_loop(tmp_path: Path, rows: int) -> None:
    bad = tmp_path / f"rows{rows}.csv"
    D.canonical_table(rate=200.0).iloc[:rows].to_csv(bad, index=False)
    args = ["replay", str(bad), "--closed-loop", "--out", str(tmp_path / "trace.parquet")]
    _fails_cleanly(args, tmp_path, bad, "cannot be flown closed-loop: input 'imu': no launch")


def test_an_infinite_acceleration(tmp_path: Path) -> None:
    """One line naming the file, the sample and its values, plain (no numpy repr), and no
    numpy RuntimeWarning from the gravity self-test before it."""
    table = D.canonical_table(rate=200.0)
    table.loc[400, "acc_x"] = np.inf
    bad = tmp_path / "inf.csv"
    table.to_csv(bad, index=False)
    reason = f"cannot be replayed: input 'acc' at sample 400: not finite (inf, {table.acc_y[400]:g}"
    _fails_cleanly(["replay", str(bad)], tmp_path, bad, reason)
    info = run_cli(["info", str(bad)], cwd=tmp_path)
    assert info.code == 0 and "invalid value" not in info.stderr, info.stderr
    assert "overflow" not in info.stderr, info.stderr  # the verdict's own checks too
    verdict = info.stdout.split("\n")[0]  # no push "peak" of 1.8e308 m/s^2 (309 digits)
    assert verdict.startswith("verdict:") and not re.search(r"\d{12}", verdict), verdict


# ---- convert of a ROS 1 bag with one corrupt chunk: the salvage reaches the output ---------


def _bag_with_another_topic(dst: Path) -> Path:
    """An IMU bag (bz2, 16 kB chunks) with a magnetometer topic no role takes, written by
    rosbags' own writer, so convert has to carry it."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    st = get_typestore(Stores.ROS1_NOETIC)
    T = st.types
    Hdr, Time, V3 = (
        T["std_msgs/msg/Header"],
        T["builtin_interfaces/msg/Time"],
        T["geometry_msgs/msg/Vector3"],
    )
    z9 = np.zeros(9)
    w = Writer(dst)
    w.set_compression(Writer.CompressionFormat.BZ2)
    w.chunk_threshold = 16 << 10
    with w:
        imu = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=st)
        mag = w.add_connection("/mag", "sensor_msgs/msg/MagneticField", typestore=st)
        for i, r in enumerate(D.canonical_table(rate=400.0).itertuples()):
            ns = D.START_NS + round(r.t * 1e9)
            hdr = Hdr(seq=i, stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="imu")
            q = T["geometry_msgs/msg/Quaternion"](x=r.q_x, y=r.q_y, z=r.q_z, w=r.q_w)
            g = V3(x=r.gyro_x, y=r.gyro_y, z=r.gyro_z)
            a = V3(x=r.acc_x, y=r.acc_y, z=r.acc_z)
            msg = T["sensor_msgs/msg/Imu"](hdr, q, z9, g, z9, a, z9)
            w.write(imu, ns, st.serialize_ros1(msg, "sensor_msgs/msg/Imu"))
            if i % 4 == 0:
                m = T["sensor_msgs/msg/MagneticField"](hdr, V3(x=0.2, y=0.01 * i, z=-0.4), z9)
                w.write(mag, ns, st.serialize_ros1(m, "sensor_msgs/msg/MagneticField"))
    return dst


def _mag_payloads(path: Path) -> dict[int, bytes]:
    """Log time -> raw /mag payload, by rosbags (a bag) or mcap's reader."""
    if path.suffix == ".bag":
        from rosbags.rosbag1 import Reader

        with Reader(path) as r:
            conns = [c for c in r.connections if c.topic == "/mag"]
            if not conns:  # connections=[] would mean every message
                return {}
            return {t: bytes(d) for _, t, d in r.messages(connections=conns)}
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        return {m.log_time: m.data for _, _, m in make_reader(fh).iter_messages(topics=["/mag"])}


@pytest.mark.parametrize("target", ["out.mcap", "out.bag"])
def test_convert_of_a_damaged_bag_writes_what_was_salvaged(tmp_path: Path, target: str) -> None:
    good = _bag_with_another_topic(tmp_path / "good.bag")
    infos = D.bag_chunk_infos(good)
    pos, lost = infos[3]
    total = sum(sum(c.values()) for _, c in infos)
    bad = D.corrupt_bag_chunk(good, tmp_path / "bad.bag", pos)
    intact = _mag_payloads(good)
    out = tmp_path / target
    result = run_cli(["convert", str(bad), str(out)], cwd=tmp_path)
    assert "Traceback" not in result.stderr
    assert result.code == 1, result.stderr  # converted, the input was damaged
    assert f"recovered {total - sum(lost.values())} of {total} messages" in result.stderr
    carried = _mag_payloads(out)
    assert len(carried) == len(intact) - lost["/mag"] > 0
    for t, data in carried.items():
        assert data == intact[t]  # byte for byte, at its own log time


# ---- a .db3 without its metadata.yaml ------------------------------------------------------


def _lone_db3(tmp_path: Path, drop_new_tables: bool) -> Path:
    from flightlog.writers.rosbag import Ros2BagWriter

    bag = Ros2BagWriter("sqlite3").write(D.throw_log(), tmp_path / "bag")
    (bag / "metadata.yaml").unlink()
    (db,) = bag.glob("*.db3")
    if drop_new_tables:  # the storage of rosbag2 before Iron: no metadata, no definitions
        con = sqlite3.connect(db)
        con.executescript("DROP TABLE metadata; DROP TABLE message_definitions; DROP TABLE schema;")
        con.close()
    return db


@pytest.mark.parametrize("old", [False, True], ids=["iron-storage", "foxy-storage"])
@pytest.mark.parametrize("named", ["file", "folder"])
def test_a_db3_without_metadata_yaml_is_read(tmp_path: Path, old: bool, named: str) -> None:
    db = _lone_db3(tmp_path, old)
    con = sqlite3.connect(db)
    expect = dict(
        con.execute(
            "SELECT topics.name, COUNT(*) FROM messages JOIN topics "
            "ON messages.topic_id = topics.id GROUP BY topics.name"
        ).fetchall()
    )
    con.close()
    got = D.info_json(db if named == "file" else db.parent, tmp_path)
    assert got["format"] == "ros2bag"
    assert got["counts"] == {t.strip("/"): n for t, n in expect.items()}
    assert any("no metadata.yaml beside bag.db3" in w for w in got["warnings"])


def test_a_db3_that_is_not_a_bag(tmp_path: Path) -> None:
    bad = tmp_path / "notes.db3"
    con = sqlite3.connect(bad)
    con.execute("CREATE TABLE notes (id INTEGER, text TEXT)")
    con.commit()
    con.close()
    _fails_cleanly(["info", str(bad)], tmp_path, bad, "without a ROS 2 topics table")
