"""Quaternion algebra against scipy's Rotation (an independent implementation)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from controller.quaternion import (
    axis_angle,
    euler_zyx,
    euler_zyx_array,
    from_axis_angle,
    qconj,
    qexp,
    qln,
    qmul,
    qpositive,
    qpow,
    rotate,
    rotation_angle,
    shortest_arc,
)

unit = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def quats(draw: st.DrawFn) -> tuple[float, float, float, float]:
    """Unit quaternions: generic, near identity and near 180 degrees, either sign."""
    kind = draw(st.sampled_from(["generic", "near_identity", "near_pi"]))
    axis = np.array([draw(unit), draw(unit), draw(unit)])
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    axis /= np.linalg.norm(axis)
    if kind == "generic":
        angle = draw(st.one_of(st.just(0.0), st.floats(1e-6, 2 * math.pi)))
    elif kind == "near_identity":  # exactly 0, or 1e-12 .. 1e-6 rad (squares stay normal floats)
        angle = draw(st.one_of(st.just(0.0), st.floats(1e-12, 1e-6)))
    else:
        angle = (
            2 * math.pi - draw(st.floats(0.0, 1e-6))
            if draw(st.booleans())
            else math.pi + draw(st.floats(-1e-6, 1e-6))
        )
    q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])
    if draw(st.booleans()):
        q = -q
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def rot(q: tuple[float, float, float, float]) -> Rotation:
    return Rotation.from_quat([q[1], q[2], q[3], q[0]])  # scipy is scalar-last


vec = st.tuples(unit, unit, unit)


@settings(max_examples=300, deadline=None)
@given(quats(), quats())
def test_product_composes_rotations(a: tuple[float, ...], b: tuple[float, ...]) -> None:
    got = rot(qmul(a, b)).as_matrix()  # type: ignore[arg-type]
    want = (rot(a) * rot(b)).as_matrix()  # type: ignore[arg-type]
    np.testing.assert_allclose(got, want, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(quats(), vec)
def test_rotate_maps_body_to_world(q: tuple[float, ...], v: tuple[float, float, float]) -> None:
    np.testing.assert_allclose(rotate(q, v), rot(q).apply(v), atol=1e-12)  # type: ignore[arg-type]
    back = rotate(qconj(q), rotate(q, v))  # type: ignore[arg-type]
    np.testing.assert_allclose(back, v, atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(quats())
def test_axis_angle_matches_rotvec(q: tuple[float, ...]) -> None:
    # scipy returns the rotation vector of angle <= pi, i.e. of the positive-scalar representative
    got = np.asarray(axis_angle(qpositive(q)))  # type: ignore[arg-type]
    want = rot(q).as_rotvec()  # type: ignore[arg-type]
    if abs(np.linalg.norm(want) - math.pi) < 1e-5:  # at pi, v and -v are the same rotation
        want = want if np.dot(got, want) >= 0 else -want
    np.testing.assert_allclose(got, want, atol=1e-9)
    assert rotation_angle(q) == pytest.approx(np.linalg.norm(axis_angle(q)), abs=1e-12)  # type: ignore[arg-type]


@settings(max_examples=300, deadline=None)
@given(quats())
def test_exp_inverts_ln(q: tuple[float, ...]) -> None:
    if q[1:] == (0.0, 0.0, 0.0):  # q = +-1: (3) gives ln q = 0, so exp(ln q) = +1 for both
        assert qln(q) == (0.0, 0.0, 0.0)  # type: ignore[arg-type]
        assert qexp(qln(q)) == (1.0, 0.0, 0.0, 0.0)  # type: ignore[arg-type]
        return
    np.testing.assert_allclose(qexp(qln(q)), q, atol=1e-12)  # type: ignore[arg-type]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_ln_and_angle_at_plus_and_minus_one(sign: float) -> None:
    """The documented behaviour at ``q = +-1``: (3) has ``|q_vec| = 0``, so ``ln q = 0``.

    For ``-1`` this loses the sign (``exp(ln(-1)) = +1``, the same rotation as ``-1``),
    the reading that makes the printed (31)-(32) return ``-q_r`` (SPEC section 2).
    """
    q = (sign, 0.0, 0.0, 0.0)
    assert qln(q) == (0.0, 0.0, 0.0)
    assert axis_angle(q) == (0.0, 0.0, 0.0)
    assert rotation_angle(q) == 0.0
    assert qexp(qln(q)) == (1.0, 0.0, 0.0, 0.0)
    assert qpow(q, 0.5) == (1.0, 0.0, 0.0, 0.0)  # exp(0.5 ln q)
    assert rot(q).magnitude() == 0.0  # scipy: +-1 is the identity rotation either way


@settings(max_examples=300, deadline=None)
@given(quats(), st.floats(-2.0, 2.0))
def test_power_scales_the_rotation(q: tuple[float, ...], p: float) -> None:
    qp = qpositive(q)  # type: ignore[arg-type]
    want = Rotation.from_rotvec(p * rot(qp).as_rotvec()).as_matrix()
    np.testing.assert_allclose(rot(qpow(qp, p)).as_matrix(), want, atol=1e-9)


def test_ln_is_zero_at_identity_and_smooth_near_it() -> None:
    assert qln((1.0, 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    tiny = from_axis_angle((1e-300, 0.0, 0.0))
    assert axis_angle(tiny)[0] == pytest.approx(1e-300, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(vec, vec)
def test_shortest_arc(u3: tuple[float, float, float], v3: tuple[float, float, float]) -> None:
    u, v = np.asarray(u3), np.asarray(v3)
    if np.linalg.norm(u) < 1e-3 or np.linalg.norm(v) < 1e-3:
        return
    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
    q = shortest_arc(tuple(u), tuple(v), (1.0, 0.0, 0.0))  # type: ignore[arg-type]
    np.testing.assert_allclose(rot(q).apply(u), v, atol=1e-12)
    angle = math.atan2(np.linalg.norm(np.cross(u, v)), np.dot(u, v))
    assert rot(q).magnitude() == pytest.approx(angle, abs=1e-9)


@pytest.mark.parametrize("eps", [0.0, 1e-9, 1e-12, 1e-15])
def test_shortest_arc_near_opposite(eps: float) -> None:
    u = np.array([eps, 0.0, -1.0])
    u /= np.linalg.norm(u)
    q = shortest_arc(tuple(u), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))  # type: ignore[arg-type]
    assert all(math.isfinite(c) for c in q)
    np.testing.assert_allclose(rot(q).apply(u), (0.0, 0.0, 1.0), atol=1e-12)


@settings(max_examples=300, deadline=None)
@given(quats())
def test_euler_zyx_matches_scipy(q: tuple[float, ...]) -> None:
    r, p, y = euler_zyx(q)  # type: ignore[arg-type]
    if abs(abs(p) - math.pi / 2) < 1e-4:  # gimbal lock: only the combination is defined
        return
    yaw, pitch, roll = rot(q).as_euler("ZYX")  # type: ignore[arg-type]
    assert p == pytest.approx(pitch, abs=1e-9)
    for got, want in ((r, roll), (y, yaw)):
        assert math.remainder(got - want, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


def test_unwrapped_yaw_is_continuous_through_two_turns() -> None:
    t = np.linspace(0.0, 1.0, 2001)
    yaw = 4 * math.pi * t  # two full turns
    qs = np.stack([np.cos(yaw / 2), 0 * t, 0 * t, np.sin(yaw / 2)], axis=1)
    wrapped = euler_zyx_array(qs)[:, 2]
    unwrapped = euler_zyx_array(qs, unwrap=True)[:, 2]
    assert np.abs(np.diff(wrapped)).max() > 6.0  # the figure's "discontinuities"
    np.testing.assert_allclose(unwrapped, yaw, atol=1e-9)
