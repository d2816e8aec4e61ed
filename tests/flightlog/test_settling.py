"""Quality after the handover: settling time and residual rate RMS against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controller import TRACE_COLUMNS, Trace
from flightlog.report.metrics import SETTLE_RATE, run_metrics, settling

COL = {n: i for i, n in enumerate(TRACE_COLUMNS)}


def ringing_trace(amp_deg: float, sigma: float, hz: float, t_end: float = 8.0) -> Trace:
    """Handed over at t = 1 s, then a roll rate amp * exp(-sigma (t - 1)) * cos(2 pi hz (t - 1))."""
    t = np.arange(0.0, t_end, 0.001)
    rows = np.zeros((len(t), len(TRACE_COLUMNS)))
    rows[:, COL["t"]] = t
    rows[:, COL["gamma_mu"]] = 1.0
    rows[:, COL["gamma_a"]] = 1.0
    rows[:, COL["gamma_R"]] = (t >= 1.0).astype(float)
    rows[:, COL["q_w"]] = 1.0
    rows[:, COL["z"]] = 1.0
    s = np.clip(t - 1.0, 0.0, None)
    rows[:, COL["gyro_x"]] = np.radians(amp_deg) * np.exp(-sigma * s) * np.cos(2 * math.pi * hz * s)
    return Trace.from_array(rows)


def test_settling_time_of_a_damped_ringing_is_where_its_envelope_crosses_the_band() -> None:
    amp, sigma, hz = 113.0, 1.5, 6.0
    t_settle, _ = settling(ringing_trace(amp, sigma, hz), 1.0)
    envelope = math.log(amp / SETTLE_RATE) / sigma  # the envelope meets the band here
    assert t_settle is not None
    assert envelope - 1.0 / hz <= t_settle <= envelope  # the last peak above it, within a cycle


def test_a_ringing_that_does_not_settle_has_no_settling_time() -> None:
    """113 -> 18 deg/s over 6 s (the ringing of issue 10) never enters a 10 deg/s band."""
    sigma = math.log(113.0 / 18.0) / 6.0
    t_settle, rms = settling(ringing_trace(113.0, sigma, 6.0, t_end=7.0), 1.0)
    assert t_settle is None
    # RMS of A e^{-s t} cos(w t) over [0, T] is about A sqrt((1 - e^{-2 s T}) / (4 s T))
    expect = 113.0 * math.sqrt((1 - math.exp(-2 * sigma * 6.0)) / (4 * sigma * 6.0))
    assert rms == pytest.approx(expect, rel=0.02)


def test_the_metrics_table_carries_both() -> None:
    metrics = {m.key: m for m in run_metrics(ringing_trace(113.0, 3.0, 6.0))}
    assert metrics["settling_time"].value == pytest.approx(
        settling(ringing_trace(113.0, 3.0, 6.0), 1.0)[0]
    )
    assert metrics["rate_rms_recovered"].unit == "°/s"
    assert metrics["rate_rms_recovered"].value > 0.0
