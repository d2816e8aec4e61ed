"""``flightlog info`` shows the whole file (issue 13, item 6): every topic with its type,
count, rate, span and role, counted as the format's own library counts it, and the log's
events; ``--json`` holds the same."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from pyulog import ULog
from rosbags.highlevel import AnyReader

from cli.main import main

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"


def _info(capsys: pytest.CaptureFixture[str], path: Path) -> tuple[dict[str, Any], str]:
    assert main(["info", str(path), "--json"]) == 0
    info: dict[str, Any] = json.loads(capsys.readouterr().out)
    assert main(["info", str(path)]) == 0
    return info, capsys.readouterr().out


def _rows(info: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {r["topic"]: r for r in info["topics"]}


def test_ros1_bag_topics_match_rosbags(real_logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = real_logs / "ardrone_imu.bag"
    info, text = _info(capsys, bag)
    rows = _rows(info)
    with AnyReader([bag]) as r:
        expected = {c.topic: (c.msgtype.replace("/msg/", "/"), c.msgcount) for c in r.connections}
        first = {c.topic: min(t for _, t, _ in r.messages([c])) for c in r.connections}
    assert {t: (row["type"], row["messages"]) for t, row in rows.items()} == expected
    assert rows["/ardrone/imu"]["roles"] == ["imu", "attitude"]
    assert rows["/ardrone/mag"]["roles"] == [] and rows["/ardrone/mag"]["messages"] == 4308
    start = info["start_ns"]
    for topic, row in rows.items():  # spans from the bag's own index
        assert row["t_first"] == pytest.approx((first[topic] - start) * 1e-9, abs=1e-9)
    assert "topics in the file (2)" in text and "/ardrone/mag" in text
    assert "sensor_msgs/MagneticField  4308" in text


@pytest.mark.parametrize("name", ["paper-test-1.ros2", "paper-test-1.ros2-mcap"])
def test_ros2_bag_topics_match_rosbags(capsys: pytest.CaptureFixture[str], name: str) -> None:
    bag = SAMPLES / name
    info, _ = _info(capsys, bag)
    with AnyReader([bag]) as r:
        expected = {c.topic: c.msgcount for c in r.connections}
    assert {t: row["messages"] for t, row in _rows(info).items()} == expected


def test_mcap_topics_match_the_mcap_library(capsys: pytest.CaptureFixture[str]) -> None:
    path = SAMPLES / "paper-test-1.mcap"
    info, _ = _info(capsys, path)
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    counts = summary.statistics.channel_message_counts
    expected = {ch.topic: counts[cid] for cid, ch in summary.channels.items()}
    rows = _rows(info)
    assert {t: row["messages"] for t, row in rows.items()} == expected
    assert rows["/truth"]["roles"] == ["truth"] and rows["/imu"]["rate_hz"] == pytest.approx(200)


@pytest.mark.parametrize("name", ["test.ulg", "sample.ulg"])
def test_ulog_topics_and_messages_match_pyulog(
    real_logs: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    path = real_logs / name
    info, text = _info(capsys, path)
    ulog = ULog(str(path))
    expected = {f"{d.name}:{d.multi_id}": len(d.data["timestamp"]) for d in ulog.data_list}
    rows = _rows(info)
    assert {t: row["messages"] for t, row in rows.items()} == expected
    assert rows["sensor_combined:0"]["roles"] == ["imu"]
    assert rows["vehicle_attitude:0"]["roles"] == ["attitude"]
    assert len(info["events"]) == len(ulog.logged_messages)
    assert {e["kind"] for e in info["events"]} <= {"message"}
    if name == "test.ulg":
        assert len(rows) == 101
        assert "[commander] Takeoff detected" in text
        assert sum("Takeoff detected" in e["text"] for e in info["events"]) == 2
