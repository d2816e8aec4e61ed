"""Issue 12, class 6: values past their range are a clear line, never an exception.

Times past the int64 nanosecond range, record lengths past 2**63, a garbled message
definition, a role map of the wrong type, an infinite or huge time in a CSV, and
nanosecond times in a canonical CSV (detected and converted, with a note).  Each case runs
the real command in a fresh interpreter and checks the exit code, the one line, the file
named, no traceback and the input unchanged.
"""

from __future__ import annotations

import json
import shutil
import struct
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.hostile import damage as D
from tests.hostile.harness import (
    assert_clean_failure,
)

M = 40


@pytest.fixture(scope="module")
def good_mcap(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from flightlog.writers.mcap import McapWriter

    return McapWriter().write(D.throw_log(), tmp_path_factory.mktemp("good") / "good.mcap")


# ---- MCAP ---------------------------------------------------------------------------------


@pytest.mark.parametrize("log_time", [2**63, 2**63 + 5, 2**64 - 1])
def test_a_log_time_past_int64_drops_that_message(
    good_mcap: Path, tmp_path: Path, log_time: int
) -> None:
    def edit(data: bytearray) -> None:
        struct.pack_into("<Q", data, D.nth_message(bytes(data), M) + 9 + 6, log_time)

    bad = D.edit_chunk(good_mcap, tmp_path / "bad.mcap", 3, edit)
    got = D.info_json(bad, tmp_path)
    total = D.topic_counts(good_mcap)
    assert sum(got["counts"].values()) == sum(total.values()) - 1
    w = got["warnings"][0]
    assert "1 message(s) with a log time past the int64 nanosecond range (year 2262) dropped" in w
    assert got["duration_s"] < 10  # the log is not stretched to the year 2262


@pytest.mark.parametrize("length", [2**63 + 7, 2**64 - 1])
def test_a_record_length_past_2_to_the_63(good_mcap: Path, tmp_path: Path, length: int) -> None:
    """The length of the 6th chunk record: the scan reads on from the next chunk."""
    data = bytearray(good_mcap.read_bytes())
    pos, starts = 8, []
    while pos + 9 <= len(data):
        op, n = struct.unpack_from("<BQ", data, pos)
        starts += [pos] if op == 0x06 else []
        pos += 9 + n
    struct.pack_into("<Q", data, starts[5] + 1, length)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    got = D.info_json(bad, tmp_path)
    lost = D.chunk_topic_counts(good_mcap, 5)
    total = D.topic_counts(good_mcap)
    assert got["counts"]["imu"] == total["/imu"] - lost["/imu"]
    assert f"a record declaring {length} bytes, past the end of the file" in got["warnings"][0]


GARBLED = [
    b"geometry_mSgs/Vector3 x\n",  # InvalidResourceName in the ROS 2 parser
    b"float64[ y\n",
    b"\xff\xfe\x00",  # not UTF-8
    b"",
]


@pytest.mark.parametrize("definition", GARBLED, ids=["bad-package", "bad-array", "binary", "empty"])
def test_a_garbled_message_definition_skips_that_channel(
    good_mcap: Path, tmp_path: Path, definition: bytes
) -> None:
    bad = D.with_schema(good_mcap, tmp_path / "bad.mcap", "sensor_msgs/msg/Imu", definition)
    result = D.run_unchanged(["info", str(bad), "--json"], tmp_path)
    assert result.code == 0 and "Error processing" not in result.stderr  # its print swallowed
    got = json.loads(result.stdout)
    got["counts"] = {s["role"]: s["count"] for s in got["streams"]}
    assert "imu" not in got["counts"] and got["counts"]["attitude"] == 670
    said = [w for w in got["warnings"] if w.startswith("/imu: ")]
    assert said and ("could not be parsed" in said[0] or "could not be decoded" in said[0])
    result = D.run_unchanged(["replay", str(bad)], tmp_path)  # the IMU is gone: a clean refusal
    assert_clean_failure(result, names=bad, reason="imu")


@pytest.mark.parametrize("roles", ["[1, 2]", '{"imu": 3}', "not json", '"imu"', "null"])
def test_a_role_map_of_the_wrong_type_is_ignored(
    good_mcap: Path, tmp_path: Path, roles: str
) -> None:
    bad = D.with_metadata(good_mcap, tmp_path / "bad.mcap", "flightlog", {"roles": roles})
    got = D.info_json(bad, tmp_path)
    assert got["counts"] == {"imu": 2680, "attitude": 670}
    assert (
        "the role map in the flightlog metadata record is damaged (not a JSON table of names); "
        "ignored" in got["warnings"]
    )


def test_a_ros2_role_map_of_the_wrong_type_is_ignored(tmp_path: Path) -> None:
    from flightlog.writers.rosbag import Ros2BagWriter

    bag = Ros2BagWriter("sqlite3").write(D.throw_log(), tmp_path / "bag")
    meta = bag / "metadata.yaml"
    text = meta.read_text()
    start = text.index("flightlog.roles: ")
    end = text.index("\n  duration:", start)
    meta.write_text(text[:start] + "flightlog.roles: '[3]'" + text[end:])
    got = D.info_json(bag, tmp_path)
    assert got["counts"] == {"imu": 2680, "attitude": 670}
    assert any("the role map in the bag's custom metadata is damaged" in w for w in got["warnings"])


# ---- CSV ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_csv() -> pd.DataFrame:
    return D.canonical_table(rate=400.0)


@pytest.mark.parametrize("value", ["inf", "-inf", "1e400"])
def test_an_infinite_time_in_a_csv(good_csv: pd.DataFrame, tmp_path: Path, value: str) -> None:
    df = good_csv.astype({"t": object})
    df.loc[100, "t"] = value
    bad = tmp_path / "bad.csv"
    df.to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert_clean_failure(result, names=bad, reason="at data row 101 is not finite")


def test_a_time_past_the_year_2262_in_a_csv(good_csv: pd.DataFrame, tmp_path: Path) -> None:
    df = good_csv.copy()
    df["t"] = df["t"] + 1e12  # seconds: 31700 years
    bad = tmp_path / "bad.csv"
    df.to_csv(bad, index=False)
    result = D.run_unchanged(["info", str(bad)], tmp_path)
    assert_clean_failure(result, names=bad, reason="past the int64 nanosecond range")


@pytest.mark.parametrize("start_ns", [0, 1_700_000_000_123_456_789], ids=["relative", "epoch"])
def test_integer_nanosecond_times_in_a_csv_are_converted(
    good_csv: pd.DataFrame, tmp_path: Path, start_ns: int
) -> None:
    df = good_csv.copy()
    df["t"] = np.round(df["t"].to_numpy() * 1e9).astype(np.int64) + start_ns
    bad = tmp_path / "ns.csv"
    df.to_csv(bad, index=False)
    got = D.info_json(bad, tmp_path)
    span = float(good_csv["t"].iloc[-1] - good_csv["t"].iloc[0])
    assert got["duration_s"] == pytest.approx(span, abs=1e-9)  # not 8.5e9 s
    assert got["start_ns"] == start_ns + round(good_csv["t"].iloc[0] * 1e9)
    note = "t holds integer nanoseconds (median step 2500000 ns, 400 Hz): converted to seconds"
    assert any(w.startswith(note) for w in got["warnings"])
    assert any(c.startswith(note) for c in got["conversions"])


def test_integer_seconds_are_not_taken_for_nanoseconds(
    good_csv: pd.DataFrame, tmp_path: Path
) -> None:
    df = good_csv.iloc[:50].copy()
    df["t"] = np.arange(50)  # a 1 Hz log in whole seconds
    p = tmp_path / "s.csv"
    df.to_csv(p, index=False)
    got = D.info_json(p, tmp_path)
    assert got["duration_s"] == 49.0
    assert not any("nanoseconds" in w for w in got["warnings"])


def test_ros2_bag_metadata_with_negative_and_nan_counts(tmp_path: Path) -> None:
    from flightlog.writers.rosbag import Ros2BagWriter

    good = Ros2BagWriter("sqlite3").write(D.throw_log(), tmp_path / "good")
    for value in ("-5", "nan"):
        bag = tmp_path / f"bag{value}"
        shutil.copytree(good, bag)
        D.set_yaml_count(bag, "/imu", value)
        result = D.run_unchanged(["info", str(bag)], tmp_path)
        if result.code:
            assert_clean_failure(result, names=bag)
        else:
            assert "imu" in result.stdout
