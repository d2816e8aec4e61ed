"""Gamma (Lemma 1), the recovery and user references and their blend, checked against the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from controller.quaternion import qconj, qmul, rotate, rotation_angle
from controller.reference import blend_references, recovery_quaternion, user_reference
from controller.switches import (
    below_switch,
    free_fall_switch,
    launch_integrand,
    spherical_bound,
)

# squares stay normal floats: a subnormal component times (2/pi) atan(|k|)/|k| may round to 0
finite = st.floats(-1e6, 1e6, allow_nan=False).filter(lambda x: x == 0 or abs(x) > 1e-150)


def random_quats(n: int, seed: int) -> np.ndarray:
    q = Rotation.random(n, random_state=seed).as_quat()  # xyzw
    q = np.roll(q, 1, axis=1)
    signs = np.where(np.random.default_rng(seed).random(n) < 0.5, -1.0, 1.0)
    return q * signs[:, None]


@settings(max_examples=500, deadline=None)
@given(st.tuples(finite, finite, finite))
def test_lemma_1_gamma_bounded_and_sign_preserving(k: tuple[float, float, float]) -> None:
    g = np.asarray(spherical_bound(k))
    kv = np.asarray(k)
    assert np.linalg.norm(g) < 1.0  # (12)
    np.testing.assert_array_equal(np.sign(g), np.sign(kv))  # (10)
    if np.linalg.norm(kv) > 0:
        np.testing.assert_allclose(
            g / np.linalg.norm(g), kv / np.linalg.norm(kv), atol=1e-12
        )  # (11): same direction
        assert np.linalg.norm(g) == pytest.approx(2 / math.pi * math.atan(np.linalg.norm(kv)))


def test_gamma_small_limit() -> None:
    np.testing.assert_allclose(
        spherical_bound((1e-15, -2e-15, 0.0)), (2 / math.pi) * np.array([1e-15, -2e-15, 0.0])
    )
    assert spherical_bound((0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)


def test_switch_limits_36_and_thresholds() -> None:
    g, a = 9.81, 9.81 / 2
    assert free_fall_switch(g, a, 10.0) > 1 - 1e-9  # supported: gamma_a -> 1
    assert free_fall_switch(0.2, a, 10.0) < 1e-9  # free fall: gamma_a -> 0 (36)
    assert free_fall_switch(a, a, 10.0) == 0.5
    # (38)/(39), SPEC's reading: 1 when below the threshold
    assert below_switch(0.0, math.pi / 4, 10.0) > 0.9996
    assert below_switch(math.pi, math.pi / 4, 10.0) < 1e-9
    # (46) integrand: ~0 at rest, ~2 during a toss above 2 g
    assert launch_integrand(g, 2 * g, 10.0) == pytest.approx(0.0, abs=1e-30)
    assert launch_integrand(3 * g, 2 * g, 10.0) == pytest.approx(2.0)


def test_recovery_quaternion_puts_thrust_axis_vertical() -> None:
    for q in random_quats(2000, 1):
        qr = recovery_quaternion(tuple(q))
        np.testing.assert_allclose(rotate(qr, (0.0, 0.0, 1.0)), (0.0, 0.0, 1.0), atol=1e-12)
        # q_r differs from q only by the tilt: a rotation about an axis perpendicular to body z
        tilt = math.acos(np.clip(rotate(tuple(q), (0.0, 0.0, 1.0))[2], -1, 1))
        assert rotation_angle(qmul(qconj(qr), tuple(q))) == pytest.approx(tilt, abs=1e-7)


@pytest.mark.parametrize("eps", [0.0, 1e-15, 1e-12, 1e-9, -1e-9])
@pytest.mark.parametrize("yaw", [0.0, 1.0, math.pi])
def test_recovery_quaternion_upside_down(eps: float, yaw: float) -> None:
    # inverted (pi about body x), a hair off it, with some yaw: never NaN, thrust axis vertical
    r = Rotation.from_euler("ZYX", [yaw, eps, math.pi + eps])
    x, y, z, w = r.as_quat()
    qr = recovery_quaternion((w, x, y, z))
    assert all(math.isfinite(c) for c in qr)
    assert abs(np.linalg.norm(qr) - 1) < 1e-12
    np.testing.assert_allclose(rotate(qr, (0.0, 0.0, 1.0)), (0.0, 0.0, 1.0), atol=1e-9)


def test_user_reference_always_the_short_way() -> None:
    qs = random_quats(2000, 2)
    us = random_quats(2000, 3)
    for q, u in zip(qs, us, strict=True):
        qj = user_reference(tuple(u), tuple(q))
        assert abs(abs(np.dot(qj, u)) - 1) < 1e-12  # +-q_usr
        assert rotation_angle(qmul(qconj(qj), tuple(q))) <= math.pi + 1e-12  # (31)
        # the alternative sign would be the long way round
        alt = tuple(-c for c in qj)
        assert rotation_angle(qmul(qconj(alt), tuple(q))) >= math.pi - 1e-12


@pytest.mark.parametrize("short", [False, True])
def test_blend_endpoints_remark_2(short: bool) -> None:
    for qr, qj in zip(random_quats(300, 4), random_quats(300, 5), strict=True):
        qr_t, qj_t = tuple(qr), tuple(qj)
        a = np.asarray(blend_references(qr_t, qj_t, 0.0, short))
        b = np.asarray(blend_references(qr_t, qj_t, 1.0, short))
        # equal as rotations (short also picks the positive representative)
        assert abs(abs(a @ qr) - 1) < 1e-12
        assert abs(abs(b @ qj) - 1) < 1e-12
        # and near the ends, continuously (no shortcut jump)
        a2 = np.asarray(blend_references(qr_t, qj_t, 1e-12, short))
        b2 = np.asarray(blend_references(qr_t, qj_t, 1 - 1e-12, short))
        np.testing.assert_allclose(a2, a, atol=1e-9)
        np.testing.assert_allclose(b2, b, atol=1e-9)


def test_blend_paper_form_equals_fractional_powers() -> None:
    # (32)-(34) == q_r^(1-g) (x) q_j^g, an independent evaluation with scipy rotvecs
    for qr, qj, g in zip(
        random_quats(200, 6), random_quats(200, 7), np.linspace(0.01, 0.99, 200), strict=True
    ):
        qr = qr if qr[0] >= 0 else -qr
        qj = qj if qj[0] >= 0 else -qj
        got = blend_references(tuple(qr), tuple(qj), float(g), False)
        r_r = Rotation.from_quat(np.roll(qr, -1))
        r_j = Rotation.from_quat(np.roll(qj, -1))
        want = Rotation.from_rotvec((1 - g) * r_r.as_rotvec()) * Rotation.from_rotvec(
            g * r_j.as_rotvec()
        )
        got_r = Rotation.from_quat(np.roll(np.asarray(got), -1))
        assert (got_r * want.inv()).magnitude() < 1e-9


def test_blend_short_variant_avoids_the_long_way() -> None:
    # q_r with a negative scalar part: the paper's powers go the long way, short-blend does not
    qr = Rotation.from_rotvec([0.0, 0.0, 0.3]).as_quat()
    qr_neg = -np.roll(qr, 1)
    qj = (1.0, 0.0, 0.0, 0.0)
    mid_paper = blend_references(tuple(qr_neg), qj, 0.5, False)
    mid_short = blend_references(tuple(qr_neg), qj, 0.5, True)
    assert rotation_angle(mid_short) == pytest.approx(0.15, abs=1e-9)  # half of 0.3 rad
    assert rotation_angle(mid_paper) > 2.0  # half of the 2 pi - 0.3 rad the other way
