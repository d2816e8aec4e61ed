"""``flightlog info`` and the command line's behaviour on bad input (one line, exit 2)."""

from __future__ import annotations

import io
import json
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from cli.main import main
from flightlog.importers import open_log
from flightlog.log.synthetic import synthetic_throw
from flightlog.run.info import describe, format_text, render_rich

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "synthetic-throw.csv"
ANSFL_MAP = REPO / "sample_logs" / "maps" / "ansfl.toml"
CANON = "t,acc_x,acc_y,acc_z,gyro_x,gyro_y,gyro_z\n"


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:  # type: ignore[type-arg]
    assert main(["info", *argv, "--json"]) == 0
    out: dict = json.loads(capsys.readouterr().out)  # type: ignore[type-arg]
    return out


def test_info_text_on_the_bundled_sample(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", str(SAMPLE)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("verdict: throw (")  # what the log shows comes first
    assert f"\n{SAMPLE}\n" in out
    for text in (
        "format      csv",
        "time source log",
        "streams",
        "imu",
        "attitude",
        "200.0",
        "5.0/5.0/5.0",
        "largest gaps: none",
        "warnings: none",
    ):
        assert text in out


def test_info_json_fields(capsys: pytest.CaptureFixture[str]) -> None:
    info = _json(capsys, str(SAMPLE))
    assert info["format"] == "csv" and info["time_source"] == "log" and info["start_utc"] is None
    imu = next(s for s in info["streams"] if s["role"] == "imu")
    assert imu["count"] == 1540 and imu["rate_hz"] == pytest.approx(200.0)
    assert imu["dt_min_s"] == pytest.approx(0.005) and imu["gaps"] == []
    assert imu["columns"] == ["acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
    assert "gravity_self_test" in info["extra"]


def test_rich_view() -> None:
    buf = io.StringIO()
    render_rich(describe(open_log(SAMPLE)), Console(file=buf, width=140))
    text = buf.getvalue()
    assert "streams" in text and "rate Hz" in text and "1540" in text


def test_info_on_real_logs(real_logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    info = _json(capsys, str(real_logs / "test.ulg"))
    assert info["start_utc"].startswith("2023-10-31T07:42:40")
    assert [s["role"] for s in info["streams"]] == ["imu", "attitude", "altitude", "pilot"]
    assert any("FRD -> FLU" in c for c in info["conversions"])
    info = _json(
        capsys, str(real_logs / "ansfl_vertical_path_1" / "IMU_1.csv"), "--mapping", str(ANSFL_MAP)
    )
    alt = next(s for s in info["streams"] if s["role"] == "altitude")
    assert alt["source"] == "GT.csv: height_above_takeoff(meters)"
    assert alt["rate_hz"] == pytest.approx(10.0, rel=1e-3)
    assert any("deg/s -> rad/s" in c for c in info["conversions"])
    assert main(["info", str(real_logs / "sample.ulg")]) == 0
    assert "4 logging dropout(s)" in capsys.readouterr().out


def test_info_reports_the_ardrone_gap(real_logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = real_logs / "ardrone_imu.bag"
    code = main(["info", str(bag), "--json"])
    captured = capsys.readouterr()
    assert code == 0, captured.err  # a failing importer is a failure here, never a skip
    info = json.loads(captured.out)
    imu = next(s for s in info["streams"] if s["role"] == "imu")
    big = max(imu["gaps"], key=lambda g: g["duration"])
    assert big["start"] == pytest.approx(34.1, abs=0.05) and big["duration"] == pytest.approx(
        1.0, abs=0.01
    )


# -- bad input: one line on stderr naming the file and the reason, exit 2, no traceback ---------


def _one_line_error(capsys: pytest.CaptureFixture[str], argv: list[str], *needles: str) -> str:
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert "Traceback" not in captured.err and captured.out == ""
    for n in needles:
        assert n in lines[0]
    return lines[0]


def test_zero_byte_and_random_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    _one_line_error(capsys, ["info", str(empty)], str(empty), "empty (0 bytes)")
    noise = tmp_path / "noise.bag"
    noise.write_bytes(np.random.default_rng(0).bytes(5000))
    _one_line_error(capsys, ["info", str(noise)], str(noise), "not a recognised flight log")
    _one_line_error(capsys, ["replay", str(noise)], str(noise), "not a recognised flight log")
    ulog = tmp_path / "noise.ulg"
    ulog.write_bytes(b"ULog\x01\x12\x35\x01" + np.random.default_rng(1).bytes(5000))
    _one_line_error(capsys, ["info", str(ulog)], str(ulog), "not a readable PX4 ULog")
    _one_line_error(capsys, ["info", str(tmp_path / "nope.csv")], "no such file")


@pytest.mark.parametrize(
    ("rows", "reason"),
    [
        ("0,0,0,9.8,0,0\n", "missing required column(s) gyro_z"),
        (
            "0,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n",
            "duplicate timestamp in column 't' at data row 3",
        ),
        (
            "0,0,0,9.8,0,0,0\n0.02,0,0,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n",
            "decreasing timestamp in column 't' at data row 3",
        ),
    ],
)
def test_bad_canonical_csv(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], rows: str, reason: str
) -> None:
    csv = tmp_path / "bad.csv"
    header = CANON.replace(",gyro_z", "") if "missing" in reason else CANON
    csv.write_text(header + rows)
    for cmd in ("info", "replay"):
        _one_line_error(capsys, [cmd, str(csv)], str(csv), reason)


def test_nan_rows_warn_and_still_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    df = synthetic_throw(rate=200.0)
    df.loc[[10, 11, 500], "acc_y"] = np.nan
    csv = tmp_path / "holes.csv"
    df.to_csv(csv, index=False)
    assert main(["info", str(csv)]) == 0
    assert (
        "3 row(s) with NaN in required columns dropped (first at data row 11)"
        in capsys.readouterr().out
    )
    assert main(["replay", str(csv)]) == 0
    out, err = capsys.readouterr()
    assert "launch (gamma_mu >= 0.5):   2.0" in out and "warning" not in out  # results only
    assert f"warning: {csv}: 3 row(s) with NaN" in err


def test_imu_without_attitude_replays_through_the_filter(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv = tmp_path / "imu_only.csv"
    synthetic_throw(rate=200.0).drop(columns=["q_w", "q_x", "q_y", "q_z"]).to_csv(csv, index=False)
    info = _json(capsys, str(csv))
    assert [s["role"] for s in info["streams"]] == ["imu"]
    assert main(["replay", str(csv)]) == 0
    out, err = capsys.readouterr()
    assert "no attitude stream: attitude estimated from the IMU" in err
    assert "launch (gamma_mu >= 0.5):   2.0" in out
    assert "free fall (gamma_a < 0.5):  2.3" in out
    assert "recovered (gamma_R >= 0.5): " in out and "none" not in out.split("recovered")[1]


def test_bad_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "log.csv"
    synthetic_throw(rate=100.0).to_csv(csv, index=False)
    mapping = tmp_path / "m.toml"
    mapping.write_text(
        '[imu]\nacc = { columns = ["acc_x", "acc_y", "acc_z"] }\ngyro = 3\nbias = 1\n'
    )
    _one_line_error(
        capsys,
        ["info", str(csv), "--mapping", str(mapping)],
        str(mapping),
        "unknown key 'imu.bias'",
    )
    mapping.write_text(
        '[imu]\nacc = { columns = ["Acc_X", "acc_y", "acc_z"] }\n'
        'gyro = { columns = ["gyro_x", "gyro_y", "gyro_z"] }\n'
    )
    _one_line_error(
        capsys,
        ["info", str(csv), "--mapping", str(mapping)],
        str(csv),
        "missing column 'Acc_X' for imu.acc",
    )


def test_absent_ulog_topic_and_truncated_ulog(
    real_logs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ulg = real_logs / "test.ulg"
    _one_line_error(
        capsys,
        ["info", str(ulg), "--topic", "imu=sensor_combined:3"],
        str(ulg),
        "imu: topic 'sensor_combined:3' is not in the log",
    )
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(ulg.read_bytes()[:150_000])
    assert main(["info", str(cut)]) == 0
    assert "looks truncated" in capsys.readouterr().out
    assert cut.stat().st_size == 150_000 and sorted(p.name for p in tmp_path.iterdir()) == [
        "cut.ulg"
    ]


def test_plain_text_lists_largest_gaps_first(tmp_path: Path) -> None:
    df = synthetic_throw(rate=100.0)
    df = df[(df["t"] < 1.0) | (df["t"] > 1.5)]
    df = df[(df["t"] < 3.0) | (df["t"] > 3.2)]
    csv = tmp_path / "gappy.csv"
    df.to_csv(csv, index=False)
    text = format_text(describe(open_log(csv)))
    gaps = text.split("largest gaps\n")[1].splitlines()
    # imu and attitude come from the same rows: each gap is listed once, naming both
    assert gaps[0].startswith("  - imu, attitude: 0.520 s without data at t = 0.990 s")
    assert gaps[1].startswith("  - imu, attitude: 0.220 s without data at t = 2.990 s")
