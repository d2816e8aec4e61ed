"""The column-at-a-time and block-at-a-time arithmetic equals the (N, k) expressions it
replaces, bit for bit (issue 27: the temporaries of a 10 M-row log)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from flightlog.log import anomalies, columns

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
