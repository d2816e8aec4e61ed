"""The Trace by column: what ``run`` stores, keeps and derives is what ``step`` computes."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from controller import TRACE_COLUMNS, ControllerInputs, DeploymentController, InputError, Trace
from controller.kernel import DERIVED_COLUMNS, N_RUN, RUN_COLUMNS
from flightlog.log.synthetic import synthetic_throw


@pytest.fixture(scope="module")
def inputs() -> ControllerInputs:
    df = synthetic_throw(rate=500.0, noise=0.05, spin=(2.0, -3.0, 6.0))
    n = len(df)
    z = np.linspace(0.0, 2.0, n)  # an altimeter, so z, z_dot and z_d are not all NaN
    q_usr = np.tile([np.cos(0.2), 0.0, 0.0, np.sin(0.2)], (n, 1))  # a pilot yaw of 0.4 rad
    return ControllerInputs.from_arrays(
        df["t"], df[["acc_x", "acc_y", "acc_z"]], df[["gyro_x", "gyro_y", "gyro_z"]],
        df[["q_w", "q_x", "q_y", "q_z"]], z=z, z_dot=np.gradient(z, df["t"]), q_usr=q_usr,
    )  # fmt: skip


def _step_rows(inputs: ControllerInputs) -> np.ndarray:
    ctl = DeploymentController()
    return np.array(
        [
            ctl.step(inputs.t[i], inputs.acc[i], inputs.gyro[i], inputs.q[i], inputs.z[i],
                     inputs.z_dot[i], inputs.q_usr[i], inputs.z_usr[i]).row
            for i in range(len(inputs))
        ]
    )  # fmt: skip


def test_every_column_is_the_bits_step_computes(inputs: ControllerInputs) -> None:
    """Stored, kept-from-the-input and derived-on-read columns alike: bit for bit."""
    trace = DeploymentController().run(inputs)
    rows = _step_rows(inputs)
    assert set(RUN_COLUMNS) | set(DERIVED_COLUMNS) < set(TRACE_COLUMNS)
    assert not set(RUN_COLUMNS) & set(DERIVED_COLUMNS)
    for i, name in enumerate(TRACE_COLUMNS):
        np.testing.assert_array_equal(trace[name], rows[:, i], err_msg=name)
    assert np.isfinite(trace["z_d"]).all() and np.ptp(trace["q_j_z"]) > 0  # exercised


def test_derived_columns_are_made_on_first_read_and_kept(inputs: ControllerInputs) -> None:
    trace = DeploymentController().run(inputs)
    assert not trace.store.has_table
    first = trace["q_r_w"]
    assert trace["q_r_w"] is first and trace["cos_xy"] is trace["cos_xy"]
    table = trace.data
    assert table.shape == (len(inputs), len(TRACE_COLUMNS)) and table.dtype == np.float64
    for i, name in enumerate(TRACE_COLUMNS):
        np.testing.assert_array_equal(table[:, i], trace[name])
    assert trace.data is table


def test_kept_inputs_are_views_not_copies(inputs: ControllerInputs) -> None:
    trace = DeploymentController().run(inputs)
    assert np.shares_memory(trace["q_x"], inputs.q) and np.shares_memory(trace["t"], inputs.t)
    with pytest.raises(ValueError):
        trace["gyro_z"][0] = 1.0  # read-only: a Trace never changes its inputs


def test_a_trace_pickles_with_every_column(inputs: ControllerInputs) -> None:
    trace = DeploymentController().run(inputs)
    again = pickle.loads(pickle.dumps(trace))
    for name in TRACE_COLUMNS:
        np.testing.assert_array_equal(again[name], trace[name])
    assert again.events == trace.events


def test_from_array_and_run_give_the_same_trace(inputs: ControllerInputs) -> None:
    trace = DeploymentController().run(inputs)
    table = Trace.from_array(np.ascontiguousarray(trace.data), trace.metadata)
    assert table.store.has_table and table.events == trace.events
    pd_frame = trace.to_frame()
    assert list(pd_frame.columns) == list(TRACE_COLUMNS)
    np.testing.assert_array_equal(pd_frame.to_numpy(), table.data)


def test_run_into_a_reused_buffer(inputs: ControllerInputs) -> None:
    buf = np.full((N_RUN, len(inputs)), np.nan)
    trace = DeploymentController().run(inputs, out=buf)
    assert np.shares_memory(trace["gamma_R"], buf) and np.shares_memory(trace["z_d"], buf)
    np.testing.assert_array_equal(trace["F"], DeploymentController().run(inputs)["F"])
    with pytest.raises(InputError, match="shape"):
        DeploymentController().run(inputs, out=np.empty((len(inputs), len(TRACE_COLUMNS))))


def test_a_block_of_rows_is_those_rows_of_every_column(inputs: ControllerInputs) -> None:
    """``rows``: derived columns computed for a block alone are the bits of the whole run."""
    whole = DeploymentController().run(inputs)
    fresh = DeploymentController().run(inputs)
    n = len(inputs)
    for start, stop in ((0, 7), (5, 300), (n - 11, n + 50), (n, n + 3)):
        block = fresh.store.rows(start, stop)
        assert block.n == len(range(n)[start:stop])
        for name in TRACE_COLUMNS:
            np.testing.assert_array_equal(block[name], whole[name][start:stop], err_msg=name)
    assert "q_r_w" not in fresh.store._arrays  # the whole Trace's derived columns: not made


def test_constant_inputs_are_one_row_and_give_the_same_trace(inputs: ControllerInputs) -> None:
    """Defaults (no altimeter, no pilot) and one value given for every sample are kept as a
    view of one row (no memory per sample), and the run is bit for bit the run of the
    same values written out N times, every column (derived ones and a block of rows too)."""
    import tracemalloc

    n = len(inputs)
    t, acc, gyro, q = (np.ascontiguousarray(a) for a in (inputs.t, inputs.acc, inputs.gyro,
                                                         inputs.q))  # fmt: skip
    yaw = np.array([np.cos(0.2), 0.0, 0.0, np.sin(0.2)])
    tracemalloc.start()
    constant = ControllerInputs.from_arrays(t, acc, gyro, q, q_usr=yaw, z_usr=1.5)
    kept = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert kept < 16 * n  # the N-row defaults (q_usr, z, z_dot, z_usr) would be 56 bytes a row
    for name in ("z", "z_dot", "q_usr", "z_usr"):
        a = getattr(constant, name)
        assert a.shape[0] == n and a.strides[0] == 0 and not a.flags.writeable, name
    written = ControllerInputs.from_arrays(
        t, acc, gyro, q, z=np.full(n, np.nan), z_dot=np.full(n, np.nan),
        q_usr=np.tile(yaw, (n, 1)), z_usr=np.full(n, 1.5),
    )  # fmt: skip
    a, b = DeploymentController().run(constant), DeploymentController().run(written)
    for name in TRACE_COLUMNS:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    part_a, part_b = Trace(a.store.rows(100, 300)), Trace(b.store.rows(100, 300))
    for name in TRACE_COLUMNS:
        np.testing.assert_array_equal(part_a[name], part_b[name], err_msg=name)
    assert np.ptp(a["q_j_z"]) > 0 and np.isnan(a["z"]).all()


def test_a_constant_reference_that_is_not_unit_is_normalised_once() -> None:
    with pytest.warns(UserWarning, match=r"q_usr: 50 of 50 quaternions were not unit"):
        inputs = ControllerInputs.from_arrays(
            np.arange(50) * 0.01, np.zeros((50, 3)), np.zeros((50, 3)),
            np.tile([1.0, 0, 0, 0], (50, 1)), q_usr=[2.0, 0.0, 0.0, 0.0],
        )  # fmt: skip
    np.testing.assert_array_equal(inputs.q_usr, np.tile([1.0, 0, 0, 0], (50, 1)))
    with pytest.raises(InputError, match="q_usr"):
        ControllerInputs.from_arrays(
            np.arange(50) * 0.01, np.zeros((50, 3)), np.zeros((50, 3)),
            np.tile([1.0, 0, 0, 0], (50, 1)), q_usr=[np.nan, 0.0, 0.0, 0.0],
        )  # fmt: skip
