"""ROS 2 bags in mcap storage through the MCAP fast path (issue 24): the same log as
rosbags reads, the bag's own checks (metadata.yaml counts, custom_data roles and
provenance), and the cases that still go through rosbags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flightlog.importers.mcap.importer as mcap_importer
from flightlog.importers import ImportOptions, open_log
from flightlog.importers.ros.bags import _read_any, mcap_storage
from flightlog.log import provenance

SAMPLES = Path(__file__).resolve().parents[2] / "sample_logs"
OPTS = ImportOptions(progress=False)


def via_rosbags(bag: Path) -> object:
    from flightlog.importers.assemble import make_plan

    return _read_any(bag, "ros2bag", make_plan(bag, OPTS), False, bag)


@pytest.mark.parametrize("name", ["paper-test-1.ros2-mcap", "failed-low-release.ros2-mcap"])
def test_fast_path_reads_what_rosbags_reads(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    bag = SAMPLES / name
    plan = mcap_storage(bag)
    assert plan is not None and plan.zstd_messages  # the samples use message compression
    calls = []
    orig = mcap_importer.McapImporter.read
    monkeypatch.setattr(
        mcap_importer.McapImporter,
        "read",
        lambda self, *a, **k: calls.append(a[0]) or orig(self, *a, **k),
    )
    fast = open_log(bag, OPTS)
    assert calls == [plan.file]  # it went through the MCAP importer
    slow = via_rosbags(bag)
    assert fast.metadata.format == "ros2bag" and fast.metadata.source == str(bag)
    assert set(fast.streams) == set(slow.streams)
    for role in slow.streams:
        np.testing.assert_array_equal(fast[role].to_numpy(), slow[role].to_numpy(), err_msg=role)
    assert fast.metadata.topic_map == slow.metadata.topic_map
    assert fast.metadata.start_ns == slow.metadata.start_ns
    prov = fast.metadata.extra[provenance.KEY]
    assert prov == slow.metadata.extra[provenance.KEY] and prov["seed"] == 0
    assert not fast.metadata.warnings


def test_metadata_yaml_counts_are_checked(tmp_path: Path) -> None:
    import shutil

    bag = tmp_path / "b"
    shutil.copytree(SAMPLES / "paper-test-1.ros2-mcap", bag)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("message_count: 3601", "message_count: 3700", 1))
    log = open_log(bag, OPTS)
    assert "fewer than metadata.yaml declares were read" in log.metadata.warnings[0]
    assert "/imu 3601 of 3700" in log.metadata.warnings[0]
    assert len(log["imu"]) == 3601


def test_other_storage_goes_through_rosbags(tmp_path: Path) -> None:
    import shutil

    assert mcap_storage(SAMPLES / "paper-test-1.ros2") is None  # sqlite3
    bag = tmp_path / "b"
    shutil.copytree(SAMPLES / "paper-test-1.ros2-mcap", bag)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace("compression_mode: message", "compression_mode: file"))
    assert mcap_storage(bag) is None  # whole-file compression: rosbags' business
