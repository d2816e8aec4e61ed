"""``flightlog convert``: conversions, and every bad input as one line on stderr."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from cli.main import main
from flightlog.importers import ImportOptions, open_log
from flightlog.importers.csv.canonical import frame_to_log
from flightlog.log.synthetic import synthetic_throw
from flightlog.log.types import FlightLog
from flightlog.writers.mcap import McapWriter
from flightlog.writers.rosbag import Ros1BagWriter, Ros2BagWriter

OPTS = ImportOptions(progress=False)


def small_log() -> FlightLog:
    log = frame_to_log(Path("mem"), synthetic_throw(rate=200.0, noise=0.01, seed=5))
    log.metadata.source = ""
    log.metadata.start_ns = 1_690_000_000_000_000_000
    return log


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    code = main(["convert", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(err: str, *needles: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and lines[0].startswith("flightlog convert: error: ")
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.mark.parametrize(
    ("name", "fmt", "expect"),
    [
        ("a.mcap", None, "mcap"),
        ("a2", None, "ros2bag"),
        ("a3", "ros2bag-mcap", "ros2bag"),
        ("a.bag", None, "ros1bag"),
        ("a.csv", None, "csv"),
    ],
)
def test_convert_ardrone(
    real_logs: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    name: str,
    fmt: str | None,
    expect: str,
) -> None:
    src = real_logs / "ardrone_imu.bag"
    out = tmp_path / name
    code, text, err = run(capsys, src, out, *(["--format", fmt] if fmt else []))
    assert code == 0, err
    assert (
        text.splitlines()[0]
        == f"wrote {out} ({fmt or expect if expect != 'ros1bag' else 'bag'}) from {src} (ros1bag)"
    )
    assert "imu" in text and " 4308 samples" in text
    original, back = open_log(src, OPTS), open_log(out, OPTS)
    assert back.metadata.format == expect
    np.testing.assert_allclose(
        back["imu"].to_numpy(), original["imu"].to_numpy(), rtol=0, atol=1e-9
    )
    if expect != "csv":
        assert "absolute start" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]  # no temporary files left


def test_convert_options_and_nothing_next_to_the_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    indir = tmp_path / "in"
    src = Ros2BagWriter().write(small_log(), indir / "bag2")
    before = sorted(indir.rglob("*"))
    out = tmp_path / "out" / "x.mcap"
    code, _, err = run(capsys, src, out, "--time-source", "header", "--topic", "imu=/imu")
    assert code == 0 and err == ""
    assert sorted(indir.rglob("*")) == before
    back = open_log(out, OPTS)
    assert back.metadata.format == "mcap" and set(back.streams) == {"imu", "attitude"}


def test_convert_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = McapWriter().write(small_log(), tmp_path / "in.mcap")
    other = McapWriter().write(small_log(), tmp_path / "other.mcap")
    data = other.read_bytes()
    code, _, err = run(capsys, src, src)
    assert code == 2
    one_error_line(err, str(src), "refusing to write over the input")
    code, _, err = run(capsys, src, other)
    assert code == 2 and other.read_bytes() == data
    one_error_line(err, "exists (use --force to replace it)")
    code, _, err = run(capsys, src, other, "--force")
    assert code == 0 and other.read_bytes() != data
    bag = Ros2BagWriter().write(small_log(), tmp_path / "bag2")
    code, _, err = run(capsys, bag, bag / "inside.mcap")
    assert code == 2
    one_error_line(err, "refusing to write over the input")
    code, _, err = run(capsys, bag / "metadata.yaml", tmp_path, "--format", "ros2bag", "--force")
    assert code == 2
    one_error_line(err, "holds the input")
    assert (bag / "metadata.yaml").is_file()


def test_truncated_mcap(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    full = McapWriter().write(small_log(), tmp_path / "full.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    code, text, err = run(capsys, cut, tmp_path / "saved.bag")
    assert code == 1  # written, but messages were lost
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith(f"flightlog convert: warning: {cut}: truncated MCAP")
    assert " messages (exact" in lines[0] and "lost log time t = " in lines[0]
    saved = open_log(tmp_path / "saved.bag", OPTS)
    assert 0 < len(saved["imu"]) < len(small_log()["imu"])
    assert text.startswith(f"wrote {tmp_path / 'saved.bag'} (bag)")


def test_truncated_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    full = Ros1BagWriter(chunk_size=8192).write(small_log(), tmp_path / "full.bag")
    cut = tmp_path / "cut.bag"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size * 2 // 3])
    code, _, err = run(capsys, cut, tmp_path / "saved.mcap")
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"flightlog convert: warning: {cut}: truncated ROS 1 bag"
    )
    stub = tmp_path / "stub.bag"
    stub.write_bytes(full.read_bytes()[:4500])
    code, _, err = run(capsys, stub, tmp_path / "nothing.mcap")
    assert code == 2 and not (tmp_path / "nothing.mcap").exists()
    one_error_line(err, str(stub), "truncated ROS 1 bag: no intact chunk")


def test_ros2_bag_without_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = Ros2BagWriter().write(small_log(), tmp_path / "bag2")
    (bag / "metadata.yaml").unlink()
    code, out, err = run(capsys, bag, tmp_path / "x.mcap")
    assert code == 0, err  # read from the storage's own tables (issue 26), with a warning
    assert "no metadata.yaml beside bag2.db3" in err
    assert (tmp_path / "x.mcap").is_file() and "wrote" in out


@pytest.mark.parametrize(
    ("name", "content", "reason"),
    [
        ("empty.mcap", b"", "the file is empty (0 bytes)"),
        ("noise.bin", os.urandom(4096), "not a recognised flight log file"),
        ("noise.mcap", b"\x89MCAP0\r\n" + os.urandom(4096), "MCAP"),
    ],
    ids=["empty.mcap", "noise.bin", "noise.mcap"],  # fixed ids: xdist's workers agree
)
def test_unreadable_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, content: bytes, reason: str
) -> None:
    p = tmp_path / name
    p.write_bytes(content)
    code, _, err = run(capsys, p, tmp_path / "x.bag")
    assert code == 2 and not (tmp_path / "x.bag").exists()
    one_error_line(err, str(p), reason)


def test_topic_that_is_not_there(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = Ros1BagWriter().write(small_log(), tmp_path / "in.bag")
    code, _, err = run(capsys, src, tmp_path / "x.mcap", "--topic", "imu=/nope")
    assert code == 2
    one_error_line(
        err,
        str(src),
        "imu: topic '/nope' is not in the log (topics: /attitude",
        "/imu (sensor_msgs/Imu)",
    )
    code, _, err = run(capsys, src, tmp_path / "x.mcap", "--topic", "imu")
    assert code == 2
    one_error_line(err, "expected ROLE=NAME")


def test_unknown_output_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = McapWriter().write(small_log(), tmp_path / "in.mcap")
    code, _, err = run(capsys, src, tmp_path / "x.parquet")
    assert code == 2
    one_error_line(err, "cannot tell the output format")
