"""The whole tick: step vs run, the paper's limits (41), (48), bad input, reset."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from controller import (
    TRACE_COLUMNS,
    ControllerInputs,
    ControllerParams,
    DeploymentController,
    FlightlogWarning,
    InputError,
)
from flightlog.log.synthetic import synthetic_throw


def throw_inputs(**kw: object) -> ControllerInputs:
    df = synthetic_throw(rate=500.0, noise=0.05, **kw)  # type: ignore[arg-type]
    return ControllerInputs.from_arrays(
        df["t"], df[["acc_x", "acc_y", "acc_z"]], df[["gyro_x", "gyro_y", "gyro_z"]],
        df[["q_w", "q_x", "q_y", "q_z"]],
    )  # fmt: skip


@pytest.mark.parametrize("variant", ["paper", "short-blend", "gated-handover", "robust"])
def test_step_and_run_agree_through_launch_free_fall_and_handover(variant: str) -> None:
    inputs = throw_inputs(spin=(2.0, -3.0, 6.0))
    params = ControllerParams(variant=variant)
    trace = DeploymentController(params).run(inputs)
    ev = trace.events
    assert ev.t_launch is not None and ev.free_falls and ev.t_recovered is not None
    ctl = DeploymentController(params)
    rows = np.array(
        [
            ctl.step(inputs.t[i], inputs.acc[i], inputs.gyro[i], inputs.q[i], inputs.z[i],
                     inputs.z_dot[i], inputs.q_usr[i], inputs.z_usr[i]).row
            for i in range(len(inputs))
        ]
    )  # fmt: skip
    np.testing.assert_allclose(rows, trace.data, atol=1e-9, rtol=0, equal_nan=True)


def test_trace_has_spec_columns_and_events() -> None:
    trace = DeploymentController().run(throw_inputs())
    spec = [
        "t",
        "acc_norm",
        "gamma_a",
        "gamma_mu",
        "gamma_theta",
        "gamma_Omega",
        "gamma_R",
        "q_w",
        "q_x",
        "q_y",
        "q_z",
        "q_r_w",
        "q_r_x",
        "q_r_y",
        "q_r_z",
        "q_j_w",
        "q_j_x",
        "q_j_y",
        "q_j_z",
        "q_d_w",
        "q_d_x",
        "q_d_y",
        "q_d_z",
        "err_x",
        "err_y",
        "err_z",
        "tau_x",
        "tau_y",
        "tau_z",
        "F",
        "f_1",
        "f_2",
        "f_3",
        "f_4",
        "omega_1",
        "omega_2",
        "omega_3",
        "omega_4",
        "z",
        "z_d",
        "cos_xy",
    ]
    assert set(spec) <= set(TRACE_COLUMNS)
    assert list(trace.to_frame().columns) == list(TRACE_COLUMNS)
    ev = trace.events
    # synthetic throw: push at 2.0-2.3 s, free fall 2.3-3.1 s, then thrust and level
    assert 2.0 < ev.t_launch < 2.1  # type: ignore[operator]
    (a, b), *_ = ev.free_falls
    assert a == pytest.approx(2.3, abs=0.01) and b == pytest.approx(3.1, abs=0.01)
    assert ev.t_recovered is not None and ev.t_recovered > b


def test_limits_48_41_gamma_R_stays_zero_on_the_ground() -> None:
    # ten minutes level on the ground at 200 Hz with sensor noise: no launch, no handover
    n = 120_000
    rng = np.random.default_rng(0)
    t = np.arange(n) / 200.0
    acc = np.tile([0.0, 0.0, 9.81], (n, 1)) + rng.normal(0, 0.3, (n, 3))
    gyro = rng.normal(0, 0.01, (n, 3))
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    trace = DeploymentController().run(ControllerInputs.from_arrays(t, acc, gyro, q))
    assert trace["gamma_mu"].max() < 1e-6  # (48) before the launch
    assert trace["gamma_R"].max() < 1e-6  # (41): near 0 before t_h
    assert trace["omega_1"].max() < 1e-3  # motors off
    assert trace.events.launches == () and trace.events.free_falls == ()


def test_limits_after_launch_48_and_41() -> None:
    trace = DeploymentController().run(throw_inputs(t_hover=4.0))
    t = trace.time
    assert trace["gamma_mu"][t > 2.5].min() > 0.999  # (48): -> 1 after t_l
    assert trace["gamma_R"][-1] > 0.999  # (41): -> 1 after t_h
    # after the handover, the reference is the user's (identity) and z_d ramps down
    qd = trace.quaternion("q_d")[-1]
    assert abs(abs(qd[0]) - 1) < 1e-6


def test_free_fall_ignores_attitude() -> None:
    trace = DeploymentController().run(throw_inputs())
    ff = trace["gamma_a"] < 1e-6
    assert ff.sum() > 100
    # in free fall the torque is pure rate damping: independent of the attitude error
    params = ControllerParams()
    kd1 = np.asarray(params.gains.K_d1) * np.asarray(params.actuator_scaling.torque)
    tau = np.stack([trace[f"tau_{c}"] for c in "xyz"], axis=1)[ff]
    w = np.stack([trace[f"gyro_{c}"] for c in "xyz"], axis=1)[ff]
    # the damping opposes the rate on every axis it acts on
    assert (np.sum(tau * w, axis=1) <= 1e-12).all()
    assert kd1.min() > 0


def test_nan_sample_is_an_error_naming_index_and_field() -> None:
    inputs = throw_inputs()
    acc = inputs.acc.copy()
    acc[123, 1] = np.nan
    with pytest.raises(InputError, match=r"'acc' at sample 123"):
        ControllerInputs.from_arrays(inputs.t, acc, inputs.gyro, inputs.q)
    q = inputs.q.copy()
    q[7] = np.nan
    with pytest.raises(InputError, match=r"'q' at sample 7"):
        ControllerInputs.from_arrays(inputs.t, inputs.acc, inputs.gyro, q)
    ctl = DeploymentController()
    with pytest.raises(InputError, match="gyro"):
        ctl.step(0.0, (0, 0, 9.81), (0, math.nan, 0), (1, 0, 0, 0))


def test_time_must_increase() -> None:
    inputs = throw_inputs()
    t = inputs.t.copy()
    t[50] = t[49]
    with pytest.raises(InputError, match=r"'t' at sample 50: time does not increase"):
        ControllerInputs.from_arrays(t, inputs.acc, inputs.gyro, inputs.q)
    ctl = DeploymentController()
    ctl.step(1.0, (0, 0, 9.81), (0, 0, 0), (1, 0, 0, 0))
    with pytest.raises(InputError, match="does not increase"):
        ctl.step(0.5, (0, 0, 9.81), (0, 0, 0), (1, 0, 0, 0))


def test_non_unit_quaternions_are_normalised_with_a_warning() -> None:
    inputs = throw_inputs()
    q = inputs.q * 1.01
    with pytest.warns(FlightlogWarning, match=r"were not unit .*normalised"):
        fixed = ControllerInputs.from_arrays(inputs.t, inputs.acc, inputs.gyro, q)
    np.testing.assert_allclose(fixed.q, inputs.q, atol=1e-12)
    with pytest.raises(InputError, match="zero quaternion"):
        ControllerInputs.from_arrays(inputs.t, inputs.acc, inputs.gyro, 0 * q)


def test_missing_altitude_never_puts_nan_in_the_outputs() -> None:
    trace = DeploymentController().run(throw_inputs())
    for name in TRACE_COLUMNS:
        if name not in ("z", "z_dot"):
            assert np.isfinite(trace[name]).all(), name


def test_reset_after_landing() -> None:
    """Deploy, land (z_usr -> 0 and on the ground), and the controller is ready again."""
    params = ControllerParams()
    ctl = DeploymentController(params)
    dt = 0.005
    t = 0.0
    q = (1.0, 0.0, 0.0, 0.0)

    def tick(acc: tuple[float, float, float], z: float, z_usr: float) -> None:
        nonlocal t
        ctl.step(t, acc, (0.0, 0.0, 0.0), q, z=z, z_dot=0.0, z_usr=z_usr)
        t += dt

    for _ in range(200):
        tick((0, 0, 9.81), 0.0, 0.5)  # on the ground
    for _ in range(40):
        tick((0, 0, 30.0), 0.5, 0.5)  # the toss
    for _ in range(40):
        tick((0, 0, 0.2), 1.5, 0.5)  # the free fall (the default gates gamma_R on one)
    for _ in range(400):
        tick((0, 0, 9.81), 1.0, 0.5)  # hovering, recovered
    out = ctl.step(t, (0, 0, 9.81), (0, 0, 0), q, z=1.0, z_dot=0.0, z_usr=0.5)
    t += dt
    assert out["gamma_mu"] > 0.99 and out["gamma_R"] > 0.99
    for _ in range(200):
        tick((0, 0, 9.81), 0.0, 0.0)  # landed, pilot asks for the ground
    out = ctl.step(t, (0, 0, 9.81), (0, 0, 0), q, z=0.0, z_dot=0.0, z_usr=0.0)
    assert ctl.resets == 1
    assert out["gamma_mu"] == 0.0 and out["gamma_R"] == 0.0 and out["omega_1"] == 0.0


def test_warning_free_default_parameters() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ControllerParams()
