"""Parameters: Table I defaults, TOML round trip, errors naming the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from controller import (
    ActuatorScaling,
    Airframe,
    ControllerParams,
    FlightlogWarning,
    Gains,
    ParameterError,
    Recovery,
)


def test_table_1_defaults() -> None:
    g = Gains()
    assert g.alpha_a == pytest.approx(9.81 / 2) and g.alpha_mu == pytest.approx(2 * 9.81)
    assert g.alpha_theta == g.alpha_Omega == pytest.approx(math.pi / 4)
    assert (g.beta_a, g.beta_theta, g.beta_Omega, g.beta_mu, g.zeta_mu, g.beta_R) == (10,) * 6
    assert (g.k_pz, g.k_dz) == (0.6, 0.25)
    assert g.K_p == (3.5, 3.5, 2.0) and g.K_d1 == (0.065,) * 3
    assert g.K_d2 == pytest.approx(tuple(0.5 * k for k in g.K_d1))


def test_toml_round_trip(tmp_path: Path) -> None:
    params = ControllerParams(
        gains=Gains(K_p=(3.0, 3.0, 1.5)),
        recovery=Recovery(z_min=1.5),
        variant="robust",
        scaling="si",
    )
    path = tmp_path / "p.toml"
    params.to_toml(path)
    back = ControllerParams.from_toml(path)
    assert back == params
    assert (back.pack() == params.pack()).all()


def test_partial_toml_keeps_defaults(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text('variant = "short-blend"\n[gains]\nbeta_R = 5\n')
    params = ControllerParams.from_toml(path)
    assert params.variant == "paper-errata" and params.gains.beta_R == 5.0  # its new name
    assert params.gains.K_p == (3.5, 3.5, 2.0) and params.actuator_scaling.name == "fl-air"


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[gains]\nK_q = 1\n", "gains.K_q"),
        ("colour = 'red'\n", "colour"),
        ("[gains]\nK_p = [1, 2]\n", "gains.K_p"),
        ("[gains]\nbeta_a = 'ten'\n", "gains.beta_a"),
        ("[gains]\nbeta_a = true\n", "gains.beta_a"),
        ("[airframe]\nmass = '0.4 kg'\n", "airframe.mass"),
        ("[recovery]\nv_zr = -1\n", "recovery.v_zr"),
        ("variant = 'fast'\n", "variant"),
        ("scaling = 'imperial'\n", "scaling"),
        ("airframe = 'bebop'\n", "airframe"),
    ],
)
def test_bad_keys_and_types_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "p.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as info:
        ControllerParams.from_toml(path)
    assert key in str(info.value) and str(path) in str(info.value)


def test_not_toml(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_text("[gains\n")
    with pytest.raises(ParameterError, match="not valid TOML"):
        ControllerParams.from_toml(path)


def test_airframe_that_cannot_lift_itself() -> None:
    with pytest.raises(ParameterError, match=r"airframe.f_max.*thrust-to-weight 0\.95 < 1"):
        Airframe(f_max=1.0)


def test_low_F_min_is_made_visible() -> None:
    with pytest.warns(FlightlogWarning, match="never righted"):
        ControllerParams(recovery=Recovery(F_min_weight=0.3))


def test_scaling_presets() -> None:
    af = Airframe()
    fl = ActuatorScaling.fl_air(af)
    assert fl.thrust == pytest.approx(8.0)
    assert fl.torque[0] == pytest.approx(4 * 0.1785 * 2.0)
    assert fl.torque[2] == pytest.approx(4 * af.c_tau * 2.0)
    assert ActuatorScaling.si().torque == (1.0, 1.0, 1.0)
    assert ControllerParams().replace(airframe=Airframe(mass=0.5)).actuator_scaling.name == "fl-air"
