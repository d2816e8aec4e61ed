"""The Trace as MCAP beside its log (issue 24): read back with mcap and mcap-ros2-support,
field by field against the Trace, and replayed again to the same Trace."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flightlog
from controller import COLUMN_UNITS, TRACE_COLUMNS
from flightlog.run.trace_io import read_trace, write_trace
from flightlog.run.trace_mcap import FIELD_NAMES, event_lines, field_name

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"


def decoded(path: Path, topics: list[str] | None = None) -> dict[str, list[tuple[int, object]]]:
    """topic -> [(log_time, message)] through the stock ROS 2 decoder."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[tuple[int, object]]] = {}
    with path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for _, ch, msg, dec in reader.iter_decoded_messages(topics=topics):
            out.setdefault(ch.topic, []).append((msg.log_time, dec))
    return out


def raw(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, bytes]]] = {}
    with path.open("rb") as fh:
        for _, ch, msg in make_reader(fh).iter_messages():
            out.setdefault(ch.topic, []).append((msg.log_time, msg.data))
    return out


@pytest.fixture(scope="module")
def replayed(tmp_path_factory: pytest.TempPathFactory) -> tuple[flightlog.ReplayResult, Path]:
    result = flightlog.replay_log(SAMPLES / "paper-test-1.mcap")
    out = tmp_path_factory.mktemp("tm") / "replay.mcap"
    write_trace(result.trace, out, log=result.log)
    return result, out


def test_fields_read_back_with_the_ros2_decoder(replayed: tuple) -> None:
    result, out = replayed
    trace = result.trace
    got = decoded(out, [f"/flightlog/trace/{p}" for p in ("state", "q", "q_r", "q_j", "q_d")])
    state = got["/flightlog/trace/state"]
    assert len(state) == len(trace)
    start = trace.metadata["start_ns"]
    assert [t for t, _ in state] == (start + np.round(trace.time * 1e9)).astype(int).tolist()
    for col in TRACE_COLUMNS:
        if col[:2] in ("q_",) or col in ("q_w", "q_x", "q_y", "q_z"):
            continue
        values = np.array([getattr(m, field_name(col)) for _, m in state])
        np.testing.assert_array_equal(values, trace[col], err_msg=col)
    for p in ("q", "q_r", "q_j", "q_d"):
        msgs = got[f"/flightlog/trace/{p}"]
        for c in "wxyz":
            values = np.array([getattr(m.quaternion, c) for _, m in msgs])
            np.testing.assert_array_equal(values, trace[f"{p}_{c}"], err_msg=f"{p}_{c}")
        assert {m.header.frame_id for _, m in msgs} == {"world"}


def test_units_provenance_and_events(replayed: tuple) -> None:
    from mcap.reader import make_reader

    result, out = replayed
    trace = result.trace
    with out.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    chans = {ch.topic: ch for ch in summary.channels.values()}
    units = json.loads(chans["/flightlog/trace/state"].metadata["units"])
    columns = json.loads(chans["/flightlog/trace/state"].metadata["columns"])
    assert units["gamma_r"] == "1" and units["thrust"] == "N" and units["omega_1"] == "rad/s"
    for fld, col in columns.items():
        assert units[fld] == COLUMN_UNITS[col]
    assert FIELD_NAMES["F"] == "thrust" and columns["gamma_omega"] == "gamma_Omega"
    prov = json.loads(records["flightlog.trace"]["metadata"])
    assert prov["variant"] == trace.metadata["variant"]
    assert prov["source"].endswith("paper-test-1.mcap")
    assert json.loads(records["flightlog.trace"]["events"]) == json.loads(
        json.dumps(trace.events.to_dict())
    )
    logs = decoded(out, ["/flightlog/trace/events"])["/flightlog/trace/events"]
    assert [m.msg for _, m in logs] == [text for _, text, _ in event_lines(trace)]
    launch = next(t for t, m in logs if m.msg.startswith("launch"))
    assert launch == trace.metadata["start_ns"] + round(trace.events.t_launch * 1e9)
    assert "launch" in logs[0][1].msg and logs[-1][1].msg.startswith("reset")


def test_the_logs_own_topics_are_copied_byte_for_byte(replayed: tuple) -> None:
    _, out = replayed
    src, mine = raw(SAMPLES / "paper-test-1.mcap"), raw(out)
    for topic, msgs in src.items():
        assert mine[topic] == msgs, topic
    assert set(mine) - set(src) == {
        f"/flightlog/trace/{p}" for p in ("state", "q", "q_r", "q_j", "q_d", "events")
    }


def test_read_trace_gives_the_trace(replayed: tuple) -> None:
    result, out = replayed
    back = read_trace(out)
    np.testing.assert_array_equal(back.data, result.trace.data[:, : len(TRACE_COLUMNS)])
    assert back.events == result.trace.events
    assert back.metadata["variant"] == result.trace.metadata["variant"]


@pytest.mark.parametrize("name", ["paper-test-1.mcap", "paper-test-1.bag", "paper-test-1.csv"])
def test_replaying_the_written_file_gives_the_same_trace(tmp_path: Path, name: str) -> None:
    """MCAP and bag inputs: their topics copied, so the replay is bit for bit the same.
    CSV: the canonical streams written as ROS messages; the importer's quaternion
    normalisation of the re-read attitude moves the last bit of some samples, which the
    closed-form switches carry into a few 1e-6 (the same as ``convert`` CSV -> MCAP)."""
    first = flightlog.replay_log(SAMPLES / name)
    out = tmp_path / "replay.mcap"
    write_trace(first.trace, out, log=first.log)
    again = flightlog.replay_log(out)
    if name.endswith(".csv"):
        np.testing.assert_allclose(again.trace.data, first.trace.data, rtol=0, atol=1e-5)
    else:
        np.testing.assert_array_equal(again.trace.data, first.trace.data)
    assert again.trace.events == first.trace.events
    assert set(again.log.metadata.topic_map) == set(first.log.metadata.topic_map)
    assert not any("/flightlog/trace" in w for w in again.log.metadata.warnings)


def test_a_trace_alone(tmp_path: Path) -> None:
    trace = read_trace(SAMPLES / "paper-test-1.golden.parquet")
    out = write_trace(trace, tmp_path / "t.mcap")
    assert set(raw(out)) == {
        f"/flightlog/trace/{p}" for p in ("state", "q", "q_r", "q_j", "q_d", "events")
    }
    np.testing.assert_array_equal(read_trace(out).data, trace.data[:, : len(TRACE_COLUMNS)])


def test_convert_of_a_trace_to_mcap(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cli.main import main

    golden = SAMPLES / "paper-test-1.golden.parquet"
    out = tmp_path / "g.mcap"
    assert main(["convert", str(golden), str(out)]) == 0
    assert "(Trace)" in capsys.readouterr().out
    np.testing.assert_array_equal(
        read_trace(out).data, read_trace(golden).data[:, : len(TRACE_COLUMNS)]
    )
    assert main(["convert", str(golden), str(out)]) == 2  # exists: --force to replace


def test_simulate_trace_as_mcap_beside_the_simulated_streams(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from cli.main import main

    out = tmp_path / "sim.mcap"
    assert main(["simulate", "paper-test-1", "--trace", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    back = read_trace(out)
    assert len(back) == summary["ticks"]
    assert back.events.t_launch == summary["events"]["t_launch"]
    topics = set(raw(out))
    assert {"/imu", "/attitude", "/flightlog/trace/state"} <= topics
    log = flightlog.open_log(out)  # the simulated streams, not the trace channels
    assert "imu" in log and not any(
        t.startswith("/flightlog/trace") for t in log.metadata.topic_map.values()
    )


def test_a_json_source_topic_is_copied_and_decodes_as_json(tmp_path: Path) -> None:
    """A JSON-encoded IMU (Foxglove-style MCAP): copied unchanged beside the trace, read
    back with ``json.loads`` field by field, and replayed again to the same Trace."""
    import math

    from mcap.writer import Writer

    t0 = 1_700_000_000 * 10**9
    src = tmp_path / "json.mcap"
    sent = []
    with src.open("wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="test")
        cid = w.register_channel(
            "/imu", "json", w.register_schema("sensor_msgs/msg/Imu", "jsonschema", b"{}")
        )
        for i in range(600):  # 3 s at 200 Hz: at rest, a push, a free fall, at rest
            ns = t0 + i * 5 * 10**6
            az = 25.0 if 300 <= i < 360 else 0.2 if 360 <= i < 440 else 9.81
            m = {
                "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "b"},
                "orientation": {
                    "x": 0.0,
                    "y": 0.0,
                    "z": math.sin(0.001 * i),
                    "w": math.cos(0.001 * i),
                },
                "orientation_covariance": [0.0] * 9,
                "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.002},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": 0.0, "y": 0.0, "z": az},
                "linear_acceleration_covariance": [0.0] * 9,
            }
            data = json.dumps(m).encode()
            sent.append((ns, data))
            w.add_message(cid, log_time=ns, data=data, publish_time=ns)
        w.finish()
    first = flightlog.replay_log(src)
    assert first.trace.events.t_launch is not None
    out = write_trace(first.trace, tmp_path / "replay.mcap", log=first.log)
    assert raw(out)["/imu"] == sent
    from mcap.reader import make_reader

    with out.open("rb") as fh:
        got = [
            (ch.message_encoding, msg.log_time, json.loads(msg.data))
            for _, ch, msg in make_reader(fh).iter_messages(topics=["/imu"])
        ]
    assert [(e, t) for e, t, _ in got] == [("json", ns) for ns, _ in sent]
    for (_, _, m), (_, data) in zip(got, sent, strict=True):
        want = json.loads(data)
        for field in ("linear_acceleration", "angular_velocity", "orientation"):
            assert m[field] == want[field]
    state = decoded(out, ["/flightlog/trace/state"])["/flightlog/trace/state"]
    assert state[0][0] == t0  # the trace on the log's clock
    again = flightlog.replay_log(out)
    np.testing.assert_array_equal(again.trace.data, first.trace.data)
