"""Report data from a Trace held by column equal those from the same Trace as one table."""

from __future__ import annotations

import numpy as np
import pytest

from controller import ControllerInputs, DeploymentController, Trace
from controller.quaternion import euler_zyx_array
from flightlog.log.synthetic import synthetic_session
from flightlog.report.context import ReportContext, Run
from flightlog.report.figures.attitude import _euler_series


@pytest.fixture(scope="module")
def traces() -> tuple[Trace, Trace]:
    df = synthetic_session(40.0, rate=500.0)  # 20 000 ticks: decimated (> 2 x 1600 bins)
    inputs = ControllerInputs.from_arrays(
        df["t"], df[["acc_x", "acc_y", "acc_z"]], df[["gyro_x", "gyro_y", "gyro_z"]],
        df[["q_w", "q_x", "q_y", "q_z"]],
    )  # fmt: skip
    by_column = DeploymentController().run(inputs)
    return by_column, Trace.from_array(np.ascontiguousarray(by_column.data), by_column.metadata)


def test_decimated_rows_do_not_depend_on_the_storage(traces: tuple[Trace, Trace]) -> None:
    by_column, table = traces
    a = ReportContext((Run("a", by_column),)).decimated(0)
    b = ReportContext((Run("b", table),)).decimated(0)
    assert a[1].shape == b[1].shape and a[1].shape[0] < len(table) // 4
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    # the envelope keeps every extreme of every signal (spikes survive decimation)
    measured = np.isfinite(table.data).any(axis=0)  # not z, z_dot: no altimeter in this log
    assert measured.sum() >= 40
    full, shown = table.data[:, measured], a[1][:, measured]
    np.testing.assert_array_equal(np.nanmax(shown, axis=0), np.nanmax(full, axis=0))
    np.testing.assert_array_equal(np.nanmin(shown, axis=0), np.nanmin(full, axis=0))


def test_euler_series_match_the_controllers_conversion(traces: tuple[Trace, Trace]) -> None:
    """Wrapped and unwrapped angles, converted once per series, as euler_zyx_array gives."""
    by_column, _ = traces
    ctx = ReportContext((Run("a", by_column),))
    cache: dict[tuple[int, str], np.ndarray] = {}
    for unwrap in (False, True):
        (_, desired, q_ang), _ = _euler_series(ctx, unwrap, cache)
        assert not desired
        expected = np.degrees(euler_zyx_array(by_column.quaternion("q"), unwrap))
        np.testing.assert_allclose(q_ang, expected, rtol=0, atol=1e-9)
    assert set(cache) == {(0, "q"), (0, "q_d")}
