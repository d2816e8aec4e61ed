"""Scenarios: TOML, bad input naming the field, the hand's kinematics, ground contact."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from controller import ControllerParams
from controller.errors import ParameterError
from controller.params import Airframe
from plant import layout as X
from plant.builtin import BUILTIN, load_scenario
from plant.ground import lifts_off, touchdown
from plant.hand import (
    H_A,
    H_P,
    H_Q,
    H_V,
    H_W,
    N_H,
    hand_series,
    hand_specific_force,
    hand_state,
    pilot_reference,
)
from plant.params import pack_airframe
from plant.scenario import Hand, JoystickKey, Pilot, Scenario

AIR = ControllerParams().airframe
G = 9.81


@pytest.mark.parametrize("name", list(BUILTIN))
def test_builtins_round_trip_through_toml(name: str, tmp_path: Path) -> None:
    s = BUILTIN[name]()
    path = tmp_path / f"{name}.toml"
    s.to_toml(path)
    back = load_scenario(path)
    assert back == s
    assert np.array_equal(back.pack(AIR), s.pack(AIR))


def test_joystick_keyframes_round_trip(tmp_path: Path) -> None:
    s = Scenario(
        pilot=Pilot(joystick=(JoystickKey(t=10.0, yaw=0.5), JoystickKey(t=12.0, roll=0.1)))
    )
    s.to_toml(tmp_path / "j.toml")
    assert load_scenario(tmp_path / "j.toml") == s


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[hand]\nbogus = 1\n", "hand.bogus"),
        ("colour = 'red'\n", "colour"),
        ("[hand]\npush_duration = -0.3\n", "hand.push_duration"),
        ("[hand]\nt_lift = -1.0\n", "hand.t_lift"),
        ("duration = -5.0\n", "duration"),
        ("[hand]\nhold_attitude = [1.0, 0.1, 0.0, 0.0]\n", "hand.hold_attitude"),
        ("[pilot]\nq_usr = [0.5, 0.5, 0.5, 0.0]\n", "pilot.q_usr"),
        ("[pilot]\nz_usr = 'high'\n", "pilot.z_usr"),
        ("[hand]\npush_profile = 'wobble'\n", "hand.push_profile"),
        ("[[pilot.joystick]]\nt = 1.0\nbad = 2\n", "pilot.joystick[0].bad"),
        ("[sensors]\ngyro_noise = -0.1\n", "sensors.gyro_noise"),
        ("[hand]\nrelease_height = 0.1\npush_direction = [0.0, 0.0, 1.0]\n", "hand.release_height"),
    ],
)
def test_bad_scenario_files_name_the_field(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as err:
        load_scenario(path)
    assert err.value.key == f"{path}: {key}"
    assert key in str(err.value)


def test_unknown_scenario_name() -> None:
    with pytest.raises(ParameterError, match="neither a built-in"):
        load_scenario("no-such-throw")


def test_airframe_that_cannot_lift_itself_names_f_max() -> None:
    with pytest.raises(ParameterError) as err:
        dataclasses.replace(AIR, f_max=0.9)
    assert err.value.key == "airframe.f_max"


def test_rates_must_divide_the_physics_rate() -> None:
    s = Scenario()
    with pytest.raises(ParameterError) as err:
        s.replace(sim=dataclasses.replace(s.sim, controller_rate=300.0)).pack(AIR)
    assert err.value.key == "sim.controller_rate"


def test_hand_push_closed_forms() -> None:
    """sin2 push: release velocity A T / 2 along the direction; spin reached at release."""
    hand = Hand(
        push_acc=20.0, push_duration=0.3, push_direction=(3.0, 0.0, 4.0), spin=(1.0, 2.0, 3.0)
    )
    sc = Scenario(hand=hand).pack(AIR)
    out = np.zeros(N_H)
    hand_state(sc, hand.t_release, out)
    np.testing.assert_allclose(
        out[H_V : H_V + 3], np.array([0.6, 0.0, 0.8]) * 20.0 * 0.3 / 2, atol=1e-12
    )
    np.testing.assert_allclose(out[H_P : H_P + 3], (0.0, 0.0, hand.release_height), atol=1e-12)
    np.testing.assert_allclose(out[H_W : H_W + 3], hand.spin, atol=1e-12)


def test_hand_kinematics_are_consistent() -> None:
    """Velocity is the derivative of position, acceleration of velocity, rate of attitude."""
    sc = Scenario(hand=Hand(spin=(2.0, -1.0, 6.0), hold_attitude=(0.8, 0.6, 0.0, 0.0))).pack(AIR)
    h = 1e-6
    for t in (4.3, 5.0, 5.9, 6.5, 7.1, 7.25):
        a, b, c = hand_series(sc, [t - h, t, t + h])
        np.testing.assert_allclose(
            (c[H_P : H_P + 3] - a[H_P : H_P + 3]) / (2 * h), b[H_V : H_V + 3], atol=1e-6
        )
        np.testing.assert_allclose(
            (c[H_V : H_V + 3] - a[H_V : H_V + 3]) / (2 * h), b[H_A : H_A + 3], atol=1e-4
        )
        qa, qc = a[H_Q : H_Q + 4], c[H_Q : H_Q + 4]
        qd = (qc - qa) / (2 * h)  # q_dot = 1/2 q (x) (0, w)
        q = b[H_Q : H_Q + 4]
        w = 2 * np.array(
            [
                q[0] * qd[1] - q[1] * qd[0] - q[2] * qd[3] + q[3] * qd[2],
                q[0] * qd[2] + q[1] * qd[3] - q[2] * qd[0] - q[3] * qd[1],
                q[0] * qd[3] - q[1] * qd[2] + q[2] * qd[1] - q[3] * qd[0],
            ]
        )
        np.testing.assert_allclose(w, b[H_W : H_W + 3], atol=1e-5)


def test_imu_reads_the_hands_specific_force() -> None:
    sc = Scenario().pack(AIR)
    out = np.zeros(N_H)
    assert hand_state(sc, 1.0, out) == X.PHASE_GROUND
    assert hand_specific_force(out) == pytest.approx((0.0, 0.0, G))
    hand_state(sc, 7.15, out)  # mid-push, level attitude: a + g e3 rotated into the body
    f = np.asarray(hand_specific_force(out))
    assert np.linalg.norm(f) == pytest.approx(
        np.linalg.norm(out[H_A : H_A + 3] + np.array([0.0, 0.0, G]))
    )
    assert np.linalg.norm(f) > 2 * G  # above the launch threshold alpha_mu


def test_pilot_landing_and_joystick() -> None:
    keys = (JoystickKey(t=2.0), JoystickKey(t=4.0, yaw=math.pi / 2))
    s = Scenario(pilot=Pilot(z_usr=0.5, t_land=10.0, v_land=0.25, joystick=keys))
    sc = s.pack(AIR)
    assert pilot_reference(sc, 9.0)[1] == 0.5
    assert pilot_reference(sc, 11.0)[1] == pytest.approx(0.25)
    assert pilot_reference(sc, 14.0)[1] == 0.0
    q, _ = pilot_reference(sc, 3.0)  # half way: yaw pi/4
    np.testing.assert_allclose(q, (math.cos(math.pi / 8), 0, 0, math.sin(math.pi / 8)), atol=1e-12)


def _flying(
    z: float, v: tuple[float, float, float], q: tuple[float, ...] = (1.0, 0, 0, 0)
) -> np.ndarray:
    x = np.zeros(X.N_X)
    x[X.X_P + 2] = z
    x[X.X_V : X.X_V + 3] = v
    x[X.X_Q : X.X_Q + 4] = q
    x[X.X_W : X.X_W + 3] = (0.3, 0.1, 2.0)
    return x


def test_touchdown_lands_crashes_or_flies_on() -> None:
    sc = Scenario().pack(AIR)
    assert touchdown(sc, _flying(0.01, (0.0, 0.0, -1.0)))[0] == X.PHASE_FLIGHT
    yawed = (math.cos(0.3), 0.02, 0.0, math.sin(0.3))
    yawed = tuple(np.asarray(yawed) / np.linalg.norm(yawed))
    x = _flying(-0.001, (0.2, 0.0, -0.5), yawed)
    phase, speed = touchdown(sc, x)
    assert phase == X.PHASE_GROUND
    assert speed == pytest.approx(math.hypot(0.2, 0.5))
    assert x[X.X_P + 2] == 0.0 and not x[X.X_V : X.X_V + 3].any() and not x[X.X_W : X.X_W + 3].any()
    assert x[X.X_Q + 1] == 0.0 and x[X.X_Q + 2] == 0.0  # settled level, heading kept
    assert math.atan2(x[X.X_Q + 3], x[X.X_Q]) == pytest.approx(0.3, abs=1e-3)
    assert touchdown(sc, _flying(-0.01, (0.0, 0.0, -3.0)))[0] == X.PHASE_CRASHED
    tipped = (math.cos(0.6), math.sin(0.6), 0.0, 0.0)  # 69 deg
    assert touchdown(sc, _flying(-0.01, (0.0, 0.0, -0.3), tipped))[0] == X.PHASE_CRASHED


def test_lift_off_needs_thrust_above_weight() -> None:
    pp = pack_airframe(AIR)
    x = _flying(0.0, (0.0, 0.0, 0.0))
    hover = math.sqrt(AIR.mass * G / 4 / AIR.k_f)
    x[X.X_M : X.X_M + 4] = 0.99 * hover
    assert not lifts_off(pp, x)
    x[X.X_M : X.X_M + 4] = 1.01 * hover
    assert lifts_off(pp, x)


def test_airframe_fields_reach_the_plant() -> None:
    air = Airframe(mass=0.5, f_max=2.5)
    pp = pack_airframe(air)
    assert pp[X.PP_MASS] == 0.5
    assert pp[X.PP_WMAX] == pytest.approx(math.sqrt(2.5 / air.k_f))


def test_a_scenarios_airframe_table_sets_the_escs_and_rotors(tmp_path: Path) -> None:
    from controller.errors import ParameterError as PE
    from plant.scenario import Scenario as S
    from sim.runner import outcomes, simulate_batch

    p = tmp_path / "fast.toml"
    p.write_text("[airframe]\nesc_startup = 0.15\ntau_motor = 0.03\n")
    fast = S.from_toml(p)
    assert (fast.airframe.esc_startup, fast.airframe.tau_motor) == (0.15, 0.03)
    fast.to_toml(tmp_path / "back.toml")
    assert S.from_toml(tmp_path / "back.toml") == fast  # the name is written too
    assert "airframe" not in S().to_mapping()  # omitted: the airframe's own values
    for text in ("esc_startup = -0.1", "tau_motor = 0.0", "esc = 1"):
        (tmp_path / "bad.toml").write_text(f"[airframe]\n{text}\n")
        with pytest.raises(PE, match="airframe"):
            S.from_toml(tmp_path / "bad.toml")
    # flown: the motors are enabled at the same instant, the thrust comes 0.85 s sooner
    slow, quick = outcomes(simulate_batch([S(), fast], seed=0))
    assert slow.t_thrust - quick.t_thrust == pytest.approx(1.0 - 0.15, abs=2e-3)
