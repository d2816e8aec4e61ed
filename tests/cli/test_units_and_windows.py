"""Trace files carry units (issue 13, item 8) and a time window crops every command
(item 7): ``--start``/``--end`` on info, replay, report and convert."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cli.main import main
from controller import COLUMN_UNITS, TRACE_COLUMNS
from flightlog.errors import FlightlogWarning, LogFormatError
from flightlog.importers import ImportOptions
from flightlog.report.metrics import metrics_dict, run_metrics
from flightlog.run.replay import replay
from flightlog.run.trace_io import read_trace, write_trace

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "sample_logs" / "paper-test-1.mcap"
OPTS = ImportOptions(progress=False)


@pytest.fixture(scope="module")
def trace():  # type: ignore[no-untyped-def]
    return replay(SAMPLE, options=OPTS).trace


def test_every_trace_column_has_an_si_unit() -> None:
    assert set(TRACE_COLUMNS) <= set(COLUMN_UNITS)
    assert COLUMN_UNITS["err_x"] == "rad" and COLUMN_UNITS["gyro_x"] == "rad/s"
    assert COLUMN_UNITS["tau_x"] == "N m" and COLUMN_UNITS["F"] == "N"
    assert COLUMN_UNITS["acc_norm"] == "m/s^2" and COLUMN_UNITS["gamma_R"] == "1"


def test_parquet_and_csv_traces_carry_the_units(tmp_path: Path, trace) -> None:  # type: ignore[no-untyped-def]
    import pyarrow.parquet as pq

    write_trace(trace, tmp_path / "t.parquet")
    schema = pq.read_schema(tmp_path / "t.parquet")
    for name in TRACE_COLUMNS:  # each field names its own unit
        assert schema.field(name).metadata == {b"unit": COLUMN_UNITS[name].encode()}
    meta = json.loads(schema.metadata[b"flightlog"])
    assert meta["units"] == {c: COLUMN_UNITS[c] for c in TRACE_COLUMNS}
    write_trace(trace, tmp_path / "t.csv")
    side = json.loads((tmp_path / "t.csv.json").read_text())
    assert side["units"]["err_y"] == "rad" and side["units"]["omega_3"] == "rad/s"


def test_a_trace_in_degrees_is_converted_and_a_wrong_unit_refused(
    tmp_path: Path,
    trace,  # type: ignore[no-untyped-def]
) -> None:
    write_trace(trace, tmp_path / "t.csv")
    df = pd.read_csv(tmp_path / "t.csv")
    df["err_x"] = np.degrees(df["err_x"])
    df.to_csv(tmp_path / "deg.csv", index=False, float_format="%.17g")
    side = json.loads((tmp_path / "t.csv.json").read_text())
    side["units"]["err_x"] = "deg"
    (tmp_path / "deg.csv.json").write_text(json.dumps(side))
    with pytest.warns(FlightlogWarning, match="err_x deg -> rad"):
        back = read_trace(tmp_path / "deg.csv")
    np.testing.assert_allclose(back["err_x"], trace["err_x"], rtol=1e-12, atol=1e-15)
    side["units"]["err_x"] = "furlong"
    (tmp_path / "deg.csv.json").write_text(json.dumps(side))
    with pytest.raises(LogFormatError, match="column 'err_x' is in 'furlong'"):
        read_trace(tmp_path / "deg.csv")


def test_report_metrics_use_the_same_units(trace) -> None:  # type: ignore[no-untyped-def]
    metrics = {m.key: m for m in run_metrics(trace)}
    err = float(np.nanmax(np.linalg.norm(np.column_stack(
        [trace[f"err_{c}"] for c in "xyz"]), axis=1)))  # fmt: skip
    assert metrics["max_error"].unit == COLUMN_UNITS["err_x"] == "rad"
    assert metrics["max_error"].value == pytest.approx(err)
    assert metrics["max_error"].text().endswith(f"({math.degrees(err):.1f}°)")
    assert metrics["max_rate"].unit == "rad/s"
    assert metrics_dict(list(metrics.values()))["max_error"]["unit"] == "rad"


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:  # type: ignore[type-arg]
    assert main([*argv, "--json"]) == 0
    out: dict = json.loads(capsys.readouterr().out)  # type: ignore[type-arg]
    return out


def test_info_json_names_stream_units(capsys: pytest.CaptureFixture[str]) -> None:
    info = _json(capsys, "info", str(SAMPLE))
    imu = next(s for s in info["streams"] if s["role"] == "imu")
    assert imu["units"] == {
        "t": "s", **{f"acc_{a}": "m/s^2" for a in "xyz"}, **{f"gyro_{a}": "rad/s" for a in "xyz"}
    }  # fmt: skip


def test_a_window_on_info_and_replay(real_logs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = str(real_logs / "ardrone_imu.bag")
    info = _json(capsys, "info", bag, "--start", "20", "--end", "25")
    imu = next(s for s in info["streams"] if s["role"] == "imu")
    assert 20.0 <= imu["t_first"] < 20.1 and 24.9 < imu["t_last"] <= 25.0
    assert info["extra"]["window"]["start_s"] == 20.0
    assert any(
        c.startswith("window: samples from 20.000 s to 25.000 s") for c in info["conversions"]
    )
    rep = _json(capsys, "replay", bag, "--start", "20", "--end", "25")
    falls = rep["events"]["free_falls"]
    assert any(a == pytest.approx(21.40, abs=0.03) and b - a > 0.4 for a, b in falls)
    assert rep["samples"] == imu["count"]
    # an absolute window: the free fall's wall-clock time (ISO 8601) finds it as well
    start = info["start_ns"]
    iso = pd.Timestamp(start + 21_000_000_000, unit="ns").isoformat() + "Z"
    rep2 = _json(capsys, "replay", bag, "--start", iso, "--end", "22.5")
    assert rep2["events"]["free_falls"][0][0] >= 21.0


def test_a_window_on_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "t.parquet"
    assert main(["replay", str(SAMPLE), "--out", str(out)]) == 0
    assert (
        main(["report", str(out), "--out", str(tmp_path / "rep"), "--start", "1", "--end", "6"])
        == 0
    )
    metrics = json.loads((tmp_path / "rep" / "metrics.json").read_text())
    assert metrics["runs"][0]["metrics"]["duration"]["value"] == pytest.approx(5.0, abs=0.01)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--start", "yesterday"], "'--start': 'yesterday' is neither seconds nor"),
        (["--start", "5", "--end", "4"], "end <= start"),
        (["--start", "2020-01-01T00:00:00"], "absolute start is unknown"),
        (["--start", "900"], "no sample between 900"),
    ],
)
def test_bad_windows_are_one_clean_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], needle: str
) -> None:
    csv = REPO / "sample_logs" / "synthetic-throw.csv"
    assert main(["info", str(csv), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
