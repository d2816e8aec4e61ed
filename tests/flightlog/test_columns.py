"""The column-at-a-time and block-at-a-time arithmetic equals the (N, k) expressions it
replaces, bit for bit (issue 27: the temporaries of a 10 M-row log)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from flightlog.log import anomalies, columns
from flightlog.log.types import FlightLog, make_stream

NAMES = ("a", "b", "c", "d")


def _frames(n: int, seed: int) -> list[pd.DataFrame]:
    """The same values as a frame of one C-ordered block, of separate columns and of
    float32 columns; with a NaN, an inf, zeros and negative zeros among them."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 4)) * rng.choice([1e-3, 1.0, 1e3], size=(n, 4))
    x[3] = [np.nan, 1.0, -0.0, 0.0]
    x[5] = [np.inf, -2.0, 0.0, -0.0]
    x[7] = 0.0
    return [
        pd.DataFrame(x, columns=list(NAMES)),
        pd.DataFrame({k: x[:, i].copy() for i, k in enumerate(NAMES)}),
        pd.DataFrame({k: x[:, i].astype(np.float32) for i, k in enumerate(NAMES)}),
    ]


@pytest.mark.parametrize("seed", [0, 1])
def test_row_norm_and_dot_equal_numpys_row_reductions(seed: int):
    for frame in _frames(1001, seed):
        for names in (NAMES[:3], NAMES):
            m = frame[list(names)].to_numpy(dtype=np.float64)
            np.testing.assert_array_equal(
                columns.row_norm(frame, names), np.linalg.norm(m, axis=1), strict=True
            )
            np.testing.assert_array_equal(
                columns.row_dot_next(frame, names), np.sum(m[:-1] * m[1:], axis=1), strict=True
            )
    empty = pd.DataFrame({k: np.zeros(0) for k in NAMES})
    assert columns.row_norm(empty, NAMES).shape == (0,)
    assert columns.row_dot_next(empty, NAMES).shape == (0,)


def _moving_mean_whole(t: np.ndarray, x: np.ndarray, width: float) -> np.ndarray:
    c = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - width / 2, side="left")
    hi = np.searchsorted(t, t + width / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


def _gyro_bound_whole(t_att: np.ndarray, t_imu: np.ndarray, rate: np.ndarray) -> np.ndarray:
    n = len(rate)
    idx = np.searchsorted(t_imu, t_att, side="left")
    b = np.clip(idx, 0, n - 1)
    inside = np.maximum.reduceat(rate, b)[:-1]
    before = rate[np.clip(idx[:-1] - 1, 0, n - 1)]
    return np.maximum(np.maximum(inside, before), rate[b[1:]])


@pytest.mark.parametrize("block", [1, 7, 64, 1 << 20])
def test_blocks_give_what_the_whole_array_gives(monkeypatch: pytest.MonkeyPatch, block: int):
    monkeypatch.setattr(columns, "BLOCK", block)
    monkeypatch.setattr(anomalies, "BLOCK", block)
    rng = np.random.default_rng(block)
    t = np.cumsum(rng.exponential(0.01, 500))  # irregular sampling, a few long gaps
    t[200:] += 0.5
    x = rng.normal(size=500)
    for width in (0.0, 0.05, 1.0, 100.0):
        np.testing.assert_array_equal(
            columns.moving_mean(t, x, width), _moving_mean_whole(t, x, width), strict=True
        )
        y = x.copy()  # into the input itself
        assert columns.moving_mean(t, y, width, out=y) is y
        np.testing.assert_array_equal(y, _moving_mean_whole(t, x, width), strict=True)
    rate = np.abs(rng.normal(size=500))
    cases = {
        "slower attitude": np.sort(rng.uniform(t[0] - 1.0, t[-1] + 1.0, 90)),
        "same clock": t.copy(),
        "faster attitude": np.sort(rng.uniform(t[0], t[-1], 2000)),
        "out of order": rng.uniform(t[0], t[-1], 90),
        "outside the IMU": np.linspace(t[-1] + 1.0, t[-1] + 2.0, 30),
        "two samples": t[[10, 400]],
    }
    for name, t_att in cases.items():
        got = anomalies._gyro_bound(t_att, t, rate)
        want = _gyro_bound_whole(t_att, t, rate)
        np.testing.assert_array_equal(got, want, err_msg=name, strict=True)


def _jumpy_log() -> FlightLog:
    """A still IMU at 100 Hz; an attitude at 50 Hz that jumps 30 times (by 20 to 49 deg)
    and turns 60 deg across a 2 s hole in its logging."""
    from scipy.spatial.transform import Rotation

    t = np.arange(0, 20.0, 0.01)
    imu = make_stream(t, **{f"{v}_{a}": np.zeros(len(t)) for v in ("acc", "gyro") for a in "xyz"})
    ta = np.concatenate([np.arange(0, 8.0, 0.02), np.arange(10.0, 20.0, 0.02)])
    angle = np.zeros(len(ta))
    for k, at in enumerate(np.linspace(1.0, 19.0, 30)):
        angle[ta >= at] = np.radians(20.0 + k) * (k % 2 == 0)  # up by 20 + k, then back
    angle[ta >= 10.0] += np.radians(60.0)
    q = Rotation.from_euler("z", angle[:, None]).as_quat(scalar_first=True)
    att = make_stream(ta, q_w=q[:, 0], q_x=q[:, 1], q_y=q[:, 2], q_z=q[:, 3])
    return FlightLog({"imu": imu, "attitude": att})


@pytest.mark.parametrize("block", [1, 7, 64])
def test_attitude_jumps_are_the_same_in_blocks(monkeypatch: pytest.MonkeyPatch, block: int):
    """Issue 27: attitude_jumps tests a block of intervals at a time; the jumps, the gap
    and their words are those of one block for the whole log."""
    log = _jumpy_log()
    whole = anomalies.attitude_jumps(log)
    monkeypatch.setattr(anomalies, "BLOCK", block)
    assert anomalies.attitude_jumps(log) == whole
    assert len(whole) == anomalies.SHOWN_JUMPS  # the largest 20 of 28
    kinds = [a.kind for a in whole]
    assert kinds.count("logging gap") == 1 and kinds.count("attitude jump") == 19
    # three steps (k = 12, 13, 14) fall in the hole: from 0 deg before it (k = 11) to
    # 20 + 14 deg after it, plus the 60 deg turn
    gap = whole[kinds.index("logging gap")]
    assert gap.t == 10.0 and "for 2.020 s (from 7.980 s)" in gap.text and "94 deg" in gap.text
    degrees = [int(a.text.split(" turns ")[1].split(" deg")[0]) for a in whole if a is not gap]
    # step k: 20 + k deg up (k even) or 20 + k - 1 back down (k odd); the 19 largest
    steps = [20 + k - k % 2 for k in range(30) if k not in (12, 13, 14)]
    assert sorted(degrees) == sorted(steps)[-19:]
    assert [a.t for a in whole] == sorted(a.t for a in whole)
