"""``flightlog convert`` keeps what the target can hold (issue 13, item 9), and a time window
(item 7): the AR.Drone bag's /ardrone/mag used to vanish without a word, and a CSV target
listed a truth stream it did not write."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from cli.main import main
from flightlog.importers import ImportOptions, open_log

REPO = Path(__file__).resolve().parents[2]
OPTS = ImportOptions(progress=False)


def _convert(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[str, str]:
    assert main(["convert", *map(str, argv)]) == 0
    return capsys.readouterr()


def _mag(path: Path) -> list[tuple[int, tuple[float, float, float], str]]:
    """(log time, field, frame) of every /ardrone/mag message, decoded by rosbags."""
    with AnyReader([path]) as r:
        conns = [c for c in r.connections if c.topic == "/ardrone/mag"]
        out = []
        for c, t, raw in r.messages(conns):
            m = r.deserialize(raw, c.msgtype)
            f = m.magnetic_field
            out.append((t, (f.x, f.y, f.z), m.header.frame_id))
    return out


@pytest.fixture(scope="module")
def source(real_logs: Path) -> Path:
    return real_logs / "ardrone_imu.bag"


@pytest.mark.parametrize(
    ("name", "fmt"), [("a.bag", "bag"), ("a2", "ros2bag"), ("a3", "ros2bag-mcap")]
)
def test_other_topics_survive_into_bags(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, fmt: str
) -> None:
    out, err = _convert(capsys, source, tmp_path / name, "--format", fmt)
    assert "not carried" not in err
    assert "other topic(s), as they were" in out
    assert _mag(tmp_path / name) == _mag(source)  # 4308 messages, same times and values
    back = open_log(tmp_path / name, OPTS)
    assert back.metadata.extra["topics"]["/ardrone/mag"]["messages"] == 4308


def test_into_mcap_the_bytes_and_schema_are_the_sources(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _convert(capsys, source, tmp_path / "a.mcap")
    with AnyReader([source]) as r:
        conns = [c for c in r.connections if c.topic == "/ardrone/mag"]
        want = [(t, bytes(raw)) for _, t, raw in r.messages(conns)]
        definition = conns[0].msgdef.data
    with (tmp_path / "a.mcap").open("rb") as fh:
        reader = make_reader(fh)
        got = [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=["/ardrone/mag"])]
        summary = reader.get_summary()
    assert summary is not None
    ch = next(c for c in summary.channels.values() if c.topic == "/ardrone/mag")
    schema = summary.schemas[ch.schema_id]
    assert got == want
    assert (ch.message_encoding, schema.encoding, schema.name) == (
        "ros1", "ros1msg", "sensor_msgs/MagneticField",
    )  # fmt: skip
    assert schema.data.decode() == definition
    # and the carried channel goes on into a bag from there
    _convert(capsys, tmp_path / "a.mcap", tmp_path / "b.bag")
    assert _mag(tmp_path / "b.bag") == _mag(source)


def test_a_csv_target_names_what_it_leaves_out(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out, err = _convert(capsys, source, tmp_path / "a.csv")
    warnings = [ln for ln in err.splitlines() if "not carried" in ln]
    assert len(warnings) == 1  # one warning, naming each thing
    assert "/ardrone/mag (sensor_msgs/MagneticField, 4308 msgs)" in warnings[0]
    assert "absolute start" in warnings[0]
    truth_sample = REPO / "sample_logs" / "paper-test-1.mcap"
    out, err = _convert(capsys, truth_sample, tmp_path / "p.csv")
    assert "truth" not in out  # the summary lists what was written
    assert "the truth stream (no place in a canonical CSV)" in err
    assert "truth" in open_log(truth_sample, OPTS).streams


def test_what_a_bag_cannot_hold_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A JSON channel beside the IMU (e.g. Foxglove diagnostics) fits MCAP, not a bag."""
    from mcap.writer import Writer

    from flightlog.writers.mcap import McapWriter

    base = open_log(REPO / "sample_logs" / "paper-test-1.mcap", OPTS)
    base.metadata.source = ""
    own = McapWriter().write(base, tmp_path / "own.mcap")
    src = tmp_path / "mixed.mcap"
    with own.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None
        with src.open("wb") as out_fh:
            w = Writer(out_fh)
            w.start(profile="ros2", library="test")
            ids: dict[int, int] = {}
            for cid, ch in summary.channels.items():
                sc = summary.schemas[ch.schema_id]
                sid = w.register_schema(sc.name, sc.encoding, sc.data)
                ids[cid] = w.register_channel(ch.topic, ch.message_encoding, sid)
            jid = w.register_channel(
                "/diagnostics", "json", w.register_schema("diag", "jsonschema", b"{}")
            )
            for _, ch, m in reader.iter_messages():
                w.add_message(ids[ch.id], log_time=m.log_time, data=m.data, publish_time=m.log_time)
            t0 = base.metadata.start_ns
            for i in range(5):
                msg: dict[str, Any] = {"level": i}
                w.add_message(jid, log_time=t0 + i, data=json.dumps(msg).encode(), publish_time=t0)
            w.finish()
    _, err = _convert(capsys, src, tmp_path / "m.bag")
    assert "/diagnostics (json messages cannot go into a ROS bag)" in err
    _, err = _convert(capsys, src, tmp_path / "m.mcap")
    assert "not carried" not in err
    with (tmp_path / "m.mcap").open("rb") as fh:
        got = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(["/diagnostics"])]
    assert got == [{"level": i} for i in range(5)]


def test_a_window_crops_streams_and_carried_topics(
    source: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    full = open_log(source, OPTS)
    start = full.metadata.start_ns
    _convert(capsys, source, tmp_path / "w.bag", "--start", "20", "--end", "25")
    log = open_log(tmp_path / "w.bag", OPTS)
    t_imu = full["imu"]["t"].to_numpy()
    inside = ((t_imu >= 20) & (t_imu <= 25)).sum()
    assert len(log["imu"]) == inside
    assert log.metadata.start_ns == start + round(t_imu[t_imu >= 20][0] * 1e9)
    mags = _mag(tmp_path / "w.bag")
    want = [m for m in _mag(source) if start + 20e9 <= m[0] <= start + 25e9]
    assert mags == want and 0 < len(mags) < 4308
    # the same window by absolute times (ISO 8601 and Unix seconds)
    iso = "2012-11-14T15:33:44.594176427"
    _convert(
        capsys, source, tmp_path / "iso.bag", "--start", iso, "--end", str((start + 25e9) / 1e9)
    )
    again = open_log(tmp_path / "iso.bag", OPTS)
    assert abs(len(again["imu"]) - inside) <= 1  # float seconds of the --end bound


# ---- the log's events go along (/rosout) -----------------------------------------------------


@pytest.mark.parametrize("name", ["u.mcap", "u.bag", "u2"])
def test_ulog_messages_survive_convert_as_rosout(
    real_logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    src = open_log(real_logs / "test.ulg", OPTS)
    _convert(capsys, real_logs / "test.ulg", tmp_path / name)
    back = open_log(tmp_path / name, OPTS)
    assert [(e.kind, e.text, e.code) for e in back.events] == [
        (e.kind, e.text, e.code) for e in src.events
    ]
    for a, b in zip(back.events, src.events, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-9)
    assert back.metadata.extra["topics"]["/rosout"]["roles"] == ["events"]
    # and on through another conversion, not doubled
    _convert(capsys, tmp_path / name, tmp_path / f"again-{name}")
    assert len(open_log(tmp_path / f"again-{name}", OPTS).events) == len(src.events)


def test_mode_changes_and_real_rosout_become_events(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    from flightlog.log.types import LogEvent
    from flightlog.writers.rosbag import Ros1BagWriter

    log = open_log(REPO / "sample_logs" / "paper-test-1.mcap", OPTS)
    log.metadata.source = ""
    log.events = [LogEvent(1.5, "mode", "THROW", 18), LogEvent(2.0, "message", "armed", 5)]
    back = open_log(Ros1BagWriter().write(log, tmp_path / "m.bag"), OPTS)
    assert [(e.t, e.kind, e.text, e.code) for e in back.events] == [
        (1.5, "mode", "THROW", 18), (2.0, "message", "armed", 5),
    ]  # fmt: skip
    # a ROS node's own /rosout lines (PlotJuggler's out.bag is one): text prefixed by the node
    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    t0 = log.metadata.start_ns
    bag = tmp_path / "rosout.bag"
    with Writer(bag) as w:
        imu = w.add_connection("/imu", "sensor_msgs/msg/Imu", typestore=store)
        out = w.add_connection("/rosout", "rosgraph_msgs/msg/Log", typestore=store)
        with AnyReader([tmp_path / "m.bag"]) as r:
            conns = [c for c in r.connections if c.topic == "/imu"]
            for _, t, raw in r.messages(conns):
                w.write(imu, t, raw)
        hdr = T["std_msgs/msg/Header"](
            seq=1, stamp=T["builtin_interfaces/msg/Time"](sec=t0 // 10**9, nanosec=0), frame_id=""
        )
        msg = T["rosgraph_msgs/msg/Log"](
            header=hdr, level=8, name="/mavros", msg="FCU: EKF failed", file="", function="",
            line=0, topics=[],
        )  # fmt: skip
        w.write(out, t0 + 3_000_000_000, store.serialize_ros1(msg, "rosgraph_msgs/msg/Log"))
    events = open_log(bag, OPTS).events
    assert [(e.kind, e.text, e.code) for e in events] == [
        ("message", "[mavros] FCU: EKF failed", 3)
    ]
    assert events[0].t == pytest.approx(3.0, abs=1e-9)
