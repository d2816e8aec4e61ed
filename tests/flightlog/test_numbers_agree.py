"""One computation of each number: info, replay, the report's metrics and batch rows agree.

On every real log (that has an IMU) and every sample: the gaps ``info`` lists are the
gaps the replay warns about (count and total, per stream), a stream's rate equals its
topic's rate where both count the same messages, and a throw's first free fall, its
launch and its recovery are the same in the replay's summary, the report's metrics and
the batch row; the batch's counts are integers.  Where a number has an independent
reference it is checked against it: gaps against the timestamps themselves, rates
against ``(count - 1) / span``.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flightlog.batch.runner import COUNTS, integer_columns, summarise
from flightlog.importers import ImportOptions, open_log
from flightlog.report.metrics import run_metrics
from flightlog.run.info import describe
from flightlog.run.replay import replay_log

REPO = Path(__file__).resolve().parents[2]
SAMPLES = REPO / "sample_logs"
ANSFL = ImportOptions(mapping=SAMPLES / "maps" / "ansfl.toml")

REAL = [
    "test.ulg",
    "sample.ulg",
    "ardrone_imu.bag",
    "ansfl_vertical_path_1/IMU_1.csv",
    "ansfl_vertical_path_7/IMU_1.csv",
    "ardupilot/dronekit-la-testdata_log171.bin",
    "ardupilot/ADGFuzz_sitl_copter_00000001.BIN",
    "ardupilot/dronekit-python_flight.tlog",
    "ardupilot/cuav_flight.tlog",
]
"""Every real log with an IMU (diaven's sample01 has none: nothing to replay)."""

SAMPLE_FILES = sorted(
    p
    for p in SAMPLES.iterdir()
    if p.suffix in {".mcap", ".bag", ".csv", ".ros2", ".ros2-mcap"}
    and not p.name.endswith(".csv.json")
)

GAP_LINE = re.compile(r"^gap: (?P<role>\w+): (?P<n>\d+) gap\(s\), (?P<total>[\d.]+) s without")


def _options(path: Path) -> ImportOptions | None:
    return ANSFL if "ansfl" in str(path) else None


def _same(cell: object, value: float | None) -> bool:
    """A batch cell (NaN/None when missing) holds ``value`` (None: missing)."""
    if value is None:
        return cell is None or bool(pd.isna(cell))
    return cell == value


def _check(path: Path) -> None:
    info = describe(open_log(path, _options(path)), with_anomalies=False)
    result = replay_log(open_log(path, _options(path)))
    # gaps: what info lists is what the replay warns about (one definition), and both
    # are the timestamps' own steps above max(0.1 s, 5 x median)
    warned = {}
    for w in result.log.metadata.warnings:
        m = GAP_LINE.match(w)
        if m:
            warned[m["role"]] = (int(m["n"]), float(m["total"]))
    for s in info["streams"]:
        if s["role"] not in ("imu", "attitude", "altitude", "pilot"):
            continue
        t = result.log[s["role"]]["t"].to_numpy()
        dt = np.diff(t)
        limit = max(0.1, 5 * float(np.median(dt))) if len(dt) else 0.0
        own = dt[dt > limit]
        assert len(s["gaps"]) == len(own)
        if len(own):
            n, total = warned[s["role"]]
            assert n == len(own)
            assert total == pytest.approx(float(own.sum()), abs=1e-3)  # printed to 1 ms
            assert total > 0  # never "0.000 s without data"
        else:
            assert s["role"] not in warned
        # rate: (count - 1) / span, the same in the streams and the topics table
        if s["count"] >= 2:
            assert s["rate_hz"] == pytest.approx((len(t) - 1) / (t[-1] - t[0]), rel=1e-12)
        for row in info["topics"]:
            same = s["role"] in (row.get("roles") or []) and row.get("messages") == s["count"]
            if same and row.get("rate_hz") is not None and row.get("t_first") is not None:
                span = row["t_last"] - row["t_first"]
                if span == pytest.approx(s["duration_s"], abs=1e-6):
                    assert row["rate_hz"] == pytest.approx(s["rate_hz"], rel=1e-6)
    # events: the replay summary, the report's metrics and the batch row say the same
    summary = result.summary()
    metrics = {m.key: m.value for m in run_metrics(result.trace)}
    row = integer_columns(pd.DataFrame([summarise(path, None, None, _options(path))]))
    r = row.iloc[0]
    ev = summary["events"]
    assert metrics["t_launch"] == ev["t_launch"]
    assert _same(r["t_launch"], ev["t_launch"])
    assert int(r["free_falls"]) == len(ev["free_falls"]) == metrics["free_falls"]
    if ev["free_falls"]:
        a, b = ev["free_falls"][0]
        assert r["first_free_fall_s"] == pytest.approx(b - a, abs=1e-12)
        assert metrics["longest_free_fall"] == pytest.approx(
            max(y - x for x, y in ev["free_falls"]), abs=1e-12
        )
    out = summary["outcome"]
    rec = out["t_recovered"]
    assert metrics["t_recovered"] == rec
    assert _same(r["t_recovered"], rec)
    assert (rec is None) == (not out["recovered"])
    if summary["verdict"]["kind"] != "throw":  # no summary calls a non-throw recovered
        assert not out["recovered"] and rec is None
    for c in COUNTS:
        if c in row:
            assert str(row[c].dtype) == "Int64"


@pytest.mark.parametrize("rel", REAL)
def test_numbers_agree_on_real_logs(real_logs: Path, rel: str) -> None:
    _check(real_logs / rel)


@pytest.mark.parametrize("path", SAMPLE_FILES, ids=[p.name for p in SAMPLE_FILES])
def test_numbers_agree_on_samples(path: Path) -> None:
    _check(path)


@pytest.mark.parametrize("name", ["paper_test_1", "paper_test_2"])
def test_simulate_prints_the_free_fall_its_report_shows(name: str) -> None:
    """``flightlog simulate`` prints the kernel's outcome; its report the Trace's events: the
    first free fall after the launch is one interval in both (first to last low tick)."""
    import plant.builtin as builtin
    from sim import simulate

    r = simulate(getattr(builtin, name)())
    ev = r.trace.events
    first = next((a, b) for a, b in ev.free_falls if ev.t_launch is not None and a >= ev.t_launch)
    assert r.outcome.free_fall == pytest.approx(first, abs=1e-9)
    low = r.trace.time[r.trace["gamma_a"] < 0.5]
    assert first[1] in low  # the end is a tick with gamma_a < 0.5, not the one after
