"""controller.rows.row_norms is numpy's row norm, bit for bit, whatever the memory layout."""

from __future__ import annotations

import numpy as np
import pytest

from controller.rows import row_norms


@pytest.mark.parametrize("k", [1, 3, 4, 7])
def test_row_norms_equal_numpys(k: int):
    rng = np.random.default_rng(k)
    a = rng.normal(size=(2001, k)) * rng.choice([1e-200, 1e-3, 1.0, 1e3, 1e200], size=(2001, k))
    a[3, 0], a[5, -1], a[7] = np.nan, np.inf, 0.0
    a[9] = -0.0
    layouts = {
        "C": a,
        "F": np.asfortranarray(a),
        "strided rows": np.repeat(a, 2, axis=0)[::2],
        "columns of a wider array": np.concatenate([a, a], axis=1)[:, :k],
        "float32": np.clip(a, -1e30, 1e30).astype(np.float32),
    }
    for name, x in layouts.items():
        with np.errstate(over="ignore"):  # 1e200 squared: inf both ways
            want = np.linalg.norm(np.asarray(x, dtype=np.float64), axis=1)
            got = row_norms(x)
        np.testing.assert_array_equal(got, want, err_msg=name, strict=True)
    assert row_norms(np.zeros((0, k))).shape == (0,)


def test_row_norms_refuses_what_is_not_a_matrix():
    for bad in (np.zeros(3), np.zeros((3, 0)), np.zeros((2, 2, 2))):
        with pytest.raises(ValueError, match="row_norms takes an"):
            row_norms(bad)


def test_sum_of_products_sums_in_order_and_needs_a_pair():
    from controller.rows import sum_of_products

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 4, 1000)) * 10.0 ** rng.integers(-8, 8, size=(2, 4, 1))
    want = ((a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]) + a[3] * b[3]
    np.testing.assert_array_equal(sum_of_products(zip(a, b, strict=True)), want, strict=True)
    rows = np.sum((a * b).T, axis=1)  # numpy's row reduction: the same order, the same bits
    np.testing.assert_array_equal(sum_of_products(zip(a, b, strict=True)), rows, strict=True)
    z = np.array([[-0.0, 1.0], [0.0, -0.0], [-0.0, -0.0]])  # signed zeros: numpy's +0.0
    for k in (1, 2):
        got = sum_of_products((z[:, j], np.ones(3)) for j in range(k))
        np.testing.assert_array_equal(np.signbit(got), np.signbit(np.sum(z[:, :k], axis=1)))
    with pytest.raises(ValueError, match="at least one pair"):
        sum_of_products([])
