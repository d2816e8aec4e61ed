"""Alignment onto the controller clock (:mod:`flightlog.log.align`), expectations worked by hand.

Times are multiples of a power of two (1/8, 1/64, 1/32 s) so that every sample
time, tick and age is exact in binary and "older than the limit" is decided by
the stated numbers, not by rounding.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flightlog.log.align import Gap, align, controller_inputs, stream_gaps, summarise_gaps
from flightlog.log.types import FlightLog, LogMetadata, make_stream
from flightlog.run.replay import replay
from flightlog.writers.csv import CsvWriter


def _imu(t: np.ndarray, acc_z: np.ndarray | float = 9.81) -> object:
    n = len(t)
    z = np.broadcast_to(np.asarray(acc_z, dtype=np.float64), (n,))
    zeros = np.zeros(n)
    return make_stream(
        t, acc_x=zeros, acc_y=zeros, acc_z=z, gyro_x=zeros, gyro_y=zeros, gyro_z=zeros
    )


def _level(t: np.ndarray) -> object:
    n = len(t)
    return make_stream(t, q_w=np.ones(n), q_x=np.zeros(n), q_y=np.zeros(n), q_z=np.zeros(n))


def _altitude_log() -> FlightLog:
    """IMU at 64 Hz for 3 s; altitude at 8 Hz from 0.25 s to 1 s and from 2 s to 3 s."""
    t_imu = np.arange(0, 193) / 64.0  # 0 .. 3 s
    t_alt = np.concatenate([np.arange(2, 9), np.arange(16, 25)]) / 8.0  # 0.25..1.0, 2.0..3.0
    alt = make_stream(t_alt, z=1.0 + t_alt, z_dot=np.full(len(t_alt), 1.0))
    streams = {"imu": _imu(t_imu), "attitude": _level(t_imu), "altitude": alt}
    return FlightLog(streams, LogMetadata(source="memory", format="memory"))  # type: ignore[arg-type]


def test_staleness_turns_altitude_into_nan() -> None:
    """Limit = max(0.25 s, 3 x 0.125 s) = 0.375 s: the hole 1.0-2.0 s is NaN after 1.375 s."""
    log = _altitude_log()
    inputs, al = controller_inputs(log)
    t = inputs.t
    assert al.staleness["altitude"] == 0.375
    fresh_sample = np.floor(t * 8.0) / 8.0  # the latest 8 Hz stamp at or before each tick
    before = t < 0.25  # before the first altitude sample: NaN, but no gap (nothing went stale)
    hole = (t > 1.375) & (t < 2.0)  # age t - 1.0 > 0.375
    held = (t > 1.0) & (t <= 1.375)  # still within the limit: the 1.0 s sample, held
    assert before.sum() == 16 and hole.sum() == 39 and held.sum() == 24
    assert np.isnan(inputs.z[before | hole]).all() and np.isnan(inputs.z_dot[hole]).all()
    ok = ~(before | hole)
    np.testing.assert_array_equal(inputs.z[held], 2.0)
    np.testing.assert_array_equal(inputs.z[ok & ~held], 1.0 + fresh_sample[ok & ~held])
    # the gap is listed once, from the first stale tick to the last one
    assert al.gaps == [Gap("altitude", 1.375 + 1 / 64, 2.0 - 1 / 64)]
    # ... while the warning gives the stream's own hole between its samples, the one
    # definition of a gap that info, replay and the report share (issue 22)
    assert [w for w in log.metadata.warnings if w.startswith("gap: altitude")] == [
        "gap: altitude: 1 gap(s), 1.000 s without data in all: 1.000 s at t = 1.000 s"
    ]


def test_a_longer_limit_bridges_the_hole() -> None:
    """With 1.0 s allowed, the 1.0 s sample is held through the hole (age at most 63/64 s)."""
    log = _altitude_log()
    al = align(log, np.arange(0, 193) / 64.0, roles=("altitude",), staleness={"altitude": 1.0})
    assert al.gaps == [] and al.staleness == {"altitude": 1.0}
    fr = al.frame
    in_hole = (fr["t"] > 1.0) & (fr["t"] < 2.0)
    assert (fr.loc[in_hole, "z"] == 2.0).all()
    assert fr["altitude_age"].max() == 63 / 64
    assert fr["altitude_age"].isna().sum() == 16  # the ticks before 0.25 s have no sample


def test_stale_attitude_holds_its_last_value_and_is_reported() -> None:
    t_imu = np.arange(0, 129) / 64.0  # 0 .. 2 s
    t_att = np.concatenate([np.arange(0, 33), np.arange(96, 129)]) / 64.0  # hole 0.5-1.5 s
    yaw = t_att  # a distinct attitude per sample: rotation of t rad about z
    att = make_stream(t_att, q_w=np.cos(yaw / 2), q_x=0 * yaw, q_y=0 * yaw, q_z=np.sin(yaw / 2))
    log = FlightLog({"imu": _imu(t_imu), "attitude": att})  # type: ignore[dict-item]
    inputs, al = controller_inputs(log)
    # limit max(0.25, 3/64) = 0.25 s: stale from tick 0.5 + 0.25 + 1/64 to 1.5 - 1/64
    assert al.gaps == [Gap("attitude", 0.75 + 1 / 64, 1.5 - 1 / 64)]
    hole = (inputs.t > 0.5) & (inputs.t < 1.5)
    np.testing.assert_array_equal(inputs.q[hole], np.tile(att.iloc[32, 1:].to_numpy(), (63, 1)))
    assert not np.isnan(inputs.q).any()
    # the warning: the stream's own hole, 0.5-1.5 s (the one definition of a gap, issue 22)
    assert any(w.startswith("gap: attitude: 1 gap(s), 1.000 s") for w in log.metadata.warnings)


def test_fixed_clock_replay_samples_the_imu_causally(tmp_path: Path) -> None:
    """``replay(rate=32)``: ticks every 1/32 s from the first IMU sample; IMU held causally."""
    t_imu = np.array([0, 3, 4, 10, 13, 16, 19, 22, 28, 31, 32]) / 128.0  # irregular, ~100 Hz
    acc_z = 9.0 + np.arange(len(t_imu)) / 10.0  # 9.0, 9.1, ...: which sample a tick holds
    log = FlightLog({"imu": _imu(t_imu, acc_z), "attitude": _level(t_imu)})  # type: ignore[dict-item]
    path = CsvWriter().write(log, tmp_path / "irregular.csv")
    res = replay(path, rate=32.0)
    # ticks 0, 4, 8, ..., 32 /128 s; the latest sample at or before each, by hand:
    #   0 -> 0 (t 0); 4 -> 2 (t 4, an exact tie counts); 8 -> 2 (t 4); 12 -> 3 (t 10);
    #   16 -> 5 (t 16); 20 -> 6 (t 19); 24 -> 7 (t 22); 28 -> 8 (t 28); 32 -> 10 (t 32)
    want_sample = [0, 2, 2, 3, 5, 6, 7, 8, 10]
    np.testing.assert_array_equal(res.inputs.t, np.arange(0, 33, 4) / 128.0)
    np.testing.assert_array_equal(res.trace.time, res.inputs.t)
    np.testing.assert_array_equal(res.inputs.acc[:, 2], acc_z[want_sample])
    np.testing.assert_allclose(res.trace["acc_norm"], acc_z[want_sample], rtol=1e-15)
    assert res.trace.metadata["rate"] == 32.0
    # without a rate the controller ticks on the IMU samples themselves
    np.testing.assert_array_equal(replay(path).inputs.t, t_imu)


def test_fixed_clock_never_sees_the_future() -> None:
    """Every value used at a tick was measured at or before it, whatever the clock."""
    rng = np.random.default_rng(3)
    t_imu = np.cumsum(rng.uniform(0.002, 0.02, 400))
    t_imu -= t_imu[0]
    log = FlightLog({"imu": _imu(t_imu, 9.0 + t_imu), "attitude": _level(t_imu)})  # type: ignore[dict-item]
    for rate in (25.0, 100.0, 333.0):
        inputs, al = controller_inputs(log, rate=rate)
        measured_at = inputs.acc[:, 2] - 9.0  # acc_z encodes its own sample time
        assert (measured_at <= inputs.t + 1e-12).all()
        assert (al.frame["imu_age"].dropna() >= 0).all()
        assert np.allclose(np.diff(inputs.t), 1.0 / rate)


@pytest.mark.parametrize("rate", [0.0, -5.0])
def test_a_rate_must_be_positive(rate: float) -> None:
    from flightlog.errors import MissingStreamError

    with pytest.raises(MissingStreamError, match="rate must be > 0"):
        controller_inputs(_altitude_log(), rate=rate)


def test_stream_gaps_counts_holes_not_hiccups() -> None:
    """Default limit max(0.1 s, 5 x median period): at 50 Hz a 60 ms hiccup is no gap."""
    t = np.concatenate(
        [np.arange(0, 51), [53], np.arange(54, 80), np.arange(130, 200), np.arange(210, 260)]
    )  # in 1/50 s: a 60 ms hiccup after 1.0 s, a 1.02 s hole after 1.58 s, 0.22 s after 3.98 s
    gaps = stream_gaps("imu", t / 50.0)
    assert [(g.start, g.end) for g in gaps] == [(79 / 50, 130 / 50), (199 / 50, 210 / 50)]
    assert [round(g.duration, 12) for g in gaps] == [1.02, 0.22]
    assert str(gaps[0]) == "imu: 1.020 s without data at t = 1.580 s"
    assert stream_gaps("imu", t / 50.0, limit=0.05) == [  # a tighter limit: the hiccup too
        Gap("imu", 50 / 50, 53 / 50),
        Gap("imu", 79 / 50, 130 / 50),
        Gap("imu", 199 / 50, 210 / 50),
    ]
    assert stream_gaps("imu", np.array([0.0])) == []


def test_summary_lists_the_largest_gaps_first() -> None:
    gaps = [Gap("imu", 1.0, 1.2), Gap("altitude", 0.5, 0.75), Gap("imu", 3.0, 3.5)]
    assert summarise_gaps(gaps) == [
        "gap: imu: 2 gap(s), 0.700 s without data in all "
        "(largest: 0.500 s at t = 3.000 s, 0.200 s at t = 1.000 s)",
        "gap: altitude: 1 gap(s), 0.250 s without data in all: 0.250 s at t = 0.500 s",
    ]


def test_imu_holes_reach_the_log_warnings() -> None:
    t = np.concatenate([np.arange(0, 65), np.arange(128, 193)]) / 64.0  # a 1 s hole at 1.0 s
    log = FlightLog({"imu": _imu(t), "attitude": _level(t)})  # type: ignore[dict-item]
    controller_inputs(log)
    assert "gap: imu: 1 gap(s), 1.000 s without data in all: 1.000 s at t = 1.000 s" in (
        log.metadata.warnings
    )


VIEWS_KEPT = int(pd.__version__.split(".")[0]) >= 3
"""pandas 3 keeps the arrays a frame is made of (``copy=False``); pandas 2 consolidates
them into one 2-D block, a copy, so the sharing below is pandas 3's."""


def test_the_estimated_attitude_reaches_the_controller_without_a_copy() -> None:
    """Issue 27: an IMU-only log's estimated attitude is one (N, 4) array shared by the
    stream and the controller's q, read-only both ways; the IMU's ages are one zero."""
    rng = np.random.default_rng(4)
    t = np.arange(400) / 64.0
    imu = _imu(t, 9.81 + rng.normal(0.0, 0.2, len(t)))
    log = FlightLog(streams={"imu": imu}, metadata=LogMetadata(source="imu.csv", format="csv"))
    inputs, al = controller_inputs(log)
    assert any("attitude estimated" in w for w in log.metadata.warnings)
    att = log["attitude"]
    q = att[["q_w", "q_x", "q_y", "q_z"]].to_numpy()
    np.testing.assert_array_equal(inputs.q, q)  # the same values as a stacked copy
    assert inputs.q.flags.c_contiguous
    if not VIEWS_KEPT:  # pandas 2 copies a frame's columns into one block: nothing shared
        return
    assert not inputs.q.flags.writeable
    assert np.shares_memory(inputs.q, att["q_w"].to_numpy())
    try:  # nothing writes through the stream into the inputs: pandas copies, or refuses
        att.loc[0, "q_w"] = 2.0
        assert att.loc[0, "q_w"] == 2.0
    except ValueError as err:
        assert "read-only" in str(err)
    assert np.array_equal(inputs.q, q)
    for role in ("imu", "attitude"):
        age = al.frame[f"{role}_age"].to_numpy()
        assert age.strides == (0,) and (age == 0.0).all() and len(age) == len(t)


def test_columns_that_are_not_one_arrays_are_copied() -> None:
    from flightlog.log.columns import _columns_of_one_array, stacked

    base = np.random.default_rng(5).normal(size=(50, 4))
    cols = [base[:, j] for j in range(4)]
    assert _columns_of_one_array(cols) is None  # its owner can be written: not shared
    base.flags.writeable = False
    whole = _columns_of_one_array(cols)
    assert whole is not None and np.shares_memory(whole, base) and not whole.flags.writeable
    np.testing.assert_array_equal(whole, base)
    wider = np.random.default_rng(6).normal(size=(50, 5))
    for name, arrays in {
        "out of order": [cols[1], cols[0], cols[2], cols[3]],
        "other arrays": [c.copy() for c in cols],
        "columns of a wider array": [wider[:, j] for j in range(4)],
        "three of four": cols[:3],
        "shifted": [base[:, j + 1] for j in range(3)],
    }.items():
        assert _columns_of_one_array(arrays) is None, name
    frame = pd.DataFrame({c: wider[:, j] for j, c in enumerate("abcd")}, copy=False)
    got = stacked(frame, list("abcd"))
    assert not np.shares_memory(got, wider) and got.flags.c_contiguous
    np.testing.assert_array_equal(got, wider[:, :4])


def test_the_imu_reaches_the_controller_without_a_copy() -> None:
    """Issue 27: an opened log holds acc and gyro as two read-only (N, 3) arrays, which the
    controller takes as they are; the stream a user holds stays the log's after a replay."""
    from flightlog.importers import ImportOptions, open_log
    from flightlog.log.columns import ACC, GYRO, VECTOR_COLUMNS, packed

    sample = Path(__file__).resolve().parents[2] / "sample_logs" / "paper-test-1.mcap"
    log = open_log(sample, ImportOptions(progress=False))
    imu = log["imu"]
    before = imu.copy()
    assert packed(imu, VECTOR_COLUMNS["imu"]) is imu or not VIEWS_KEPT  # packed once
    inputs, _ = controller_inputs(log)
    assert log["imu"] is imu  # a replay replaces no stream a user may hold
    pd.testing.assert_frame_equal(imu, before)  # the same values, columns and order
    np.testing.assert_array_equal(inputs.acc, before[list(ACC)].to_numpy())
    np.testing.assert_array_equal(inputs.gyro, before[list(GYRO)].to_numpy())
    if not VIEWS_KEPT:
        return
    for name, got in (("acc", inputs.acc), ("gyro", inputs.gyro)):
        assert np.shares_memory(got, imu[f"{name}_x"].to_numpy()), name
        assert not got.flags.writeable and got.flags.c_contiguous, name
    try:  # nothing writes through the stream into the inputs: pandas copies, or refuses
        imu.loc[0, "acc_x"] = 99.0
    except ValueError as err:
        assert "read-only" in str(err)
    assert inputs.acc[0, 0] == before.loc[0, "acc_x"]


def test_a_users_writable_array_is_copied_not_shared() -> None:
    """Columns that view a writable array (a frame built on a user's (N, 3) array without a
    copy) are packed into a new array and stacked as a copy: writing into the user's
    array never reaches a replay's inputs."""
    from flightlog.log.columns import ACC, GYRO, VECTOR_COLUMNS, packed, stacked

    t = np.arange(300) / 64.0
    rng = np.random.default_rng(7)
    a, w = rng.normal(size=(len(t), 3)), rng.normal(size=(len(t), 3))
    frame = pd.DataFrame({"t": t, **dict(zip(ACC, a.T, strict=True))}, copy=False)
    frame = pd.DataFrame(
        {**{c: frame[c] for c in frame}, **{c: w[:, j] for j, c in enumerate(GYRO)}}, copy=False
    )
    got = stacked(frame, GYRO)
    assert not np.shares_memory(got, w) and got.flags.writeable
    imu = packed(frame, VECTOR_COLUMNS["imu"])
    assert imu is not frame
    for c in (GYRO[0], ACC[1]):
        assert not np.shares_memory(imu[c].to_numpy(), w) and not np.shares_memory(
            imu[c].to_numpy(), a
        )
    log = FlightLog({"imu": imu, "attitude": _level(t)})  # type: ignore[dict-item]
    inputs, _ = controller_inputs(log)
    w[1, 0] = 42.0
    assert inputs.gyro[1, 0] != 42.0


def test_packing_refuses_nothing_it_cannot_pack() -> None:
    """Frames without a group's columns, or with duplicate names, come back as they were;
    other columns keep their values and order."""
    from flightlog.log.columns import VECTOR_COLUMNS, _columns_of_one_array, packed

    groups = VECTOR_COLUMNS["imu"]
    partial = pd.DataFrame({"t": [0.0, 1.0], "acc_x": [1.0, 2.0]})
    assert packed(partial, groups) is partial
    dup = pd.DataFrame(np.ones((2, 3)), columns=["acc_x", "acc_y", "acc_y"])
    assert packed(dup, groups) is dup
    frame = pd.DataFrame(
        {
            "t": [0.0, 1.0, 2.0],
            "acc_x": [1.0, 2, 3],
            "acc_y": [4.0, 5, 6],
            "acc_z": [7.0, 8, 9],
            "temperature": [20.0, 21, 22],
        }
    )
    got = packed(frame, groups)
    pd.testing.assert_frame_equal(got, frame)
    block = _columns_of_one_array([got[c].to_numpy() for c in ("acc_x", "acc_y", "acc_z")])
    assert block is not None or not VIEWS_KEPT
