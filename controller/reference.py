"""Attitude references of section V: recovery (28)-(30), user (31), blend (32)-(34)."""

from __future__ import annotations

from controller.jit import jit
from controller.quaternion import (
    Quat,
    Vec3,
    qconj,
    qexp,
    qln,
    qmul,
    qneg,
    qpositive,
    rotate,
    shortest_arc,
)

E3: Vec3 = (0.0, 0.0, 1.0)
BODY_X: Vec3 = (1.0, 0.0, 0.0)


@jit
def recovery_parts(q: Quat) -> tuple[Vec3, Quat, Quat]:
    """``(n, q_b, q_r)`` of (28)-(30) (see :func:`recovery_quaternion`).

    ``n[2]`` is also cos(theta_xy) of (5), and ``q_b = q_r* (x) q`` is the
    ``q_re`` of (38), so the kernel takes both from here instead of computing
    them again.
    """
    n = rotate(qconj(q), E3)  # (28)
    q_b = shortest_arc(n, E3, BODY_X)  # (29)
    return n, q_b, qmul(q, qconj(q_b))  # (30)


@jit
def recovery_quaternion(q: Quat) -> Quat:
    """q_r (28)-(30): the attitude nearest to ``q`` whose thrust axis is vertical.

    ``n = q* (x) e3 (x) q`` is the world vertical seen in the body (28); ``q_b`` is
    the shortest arc taking ``n`` to ``e3`` (29); ``q_r = q (x) q_b*`` (30).  Exactly
    upside down the arc is pi about body x (SPEC); within any distance of it the
    arc's axis is the horizontal part of ``n``, which is accurate to the last bit.
    """
    return recovery_parts(q)[2]


@jit
def user_reference(q_usr: Quat, q: Quat) -> Quat:
    """q_j (31): ``q_usr`` or ``-q_usr``, whichever is the short way from ``q``.

    ``sign(pi - ||2 ln(q_usr* (x) q)||)`` is the sign of the scalar part of
    ``q_usr* (x) q``; a scalar part of exactly 0 counts as +.
    """
    q_je = qmul(qconj(q_usr), q)
    if q_je[0] >= 0.0:  # (31)
        return q_usr
    return qneg(q_usr)


@jit
def blend_references(q_r: Quat, q_j: Quat, gamma_R: float, short: bool) -> Quat:
    """q_d (32)-(34): ``q_r (x) exp(-gamma_R ln q_r) (x) q_j (x) exp(-(1-gamma_R) ln q_j)``.

    Equal to ``q_r^(1-gamma_R) (x) q_j^gamma_R``: ``q_r`` at gamma_R = 0, ``q_j`` at 1
    (Remark 2).  With ``short`` (variants ``short-blend``, ``robust``) both are first
    put in the hemisphere of non-negative scalar part, so the fractional powers
    never take the long way round.
    """
    if short:
        q_r = qpositive(q_r)
        q_j = qpositive(q_j)
    # Shortcuts for the end points, the common case on the ground and in hover
    # where tanh has saturated: exp(0) = 1 and q (x) exp(-ln q) = 1, except for
    # q = -1 whose ln is 0 by (3) (then the product is -1, kept as printed).
    if gamma_R == 0.0 and (q_j[1] != 0.0 or q_j[2] != 0.0 or q_j[3] != 0.0):
        return q_r
    if gamma_R == 1.0 and (q_r[1] != 0.0 or q_r[2] != 0.0 or q_r[3] != 0.0):
        return q_j
    lr = qln(q_r)
    lj = qln(q_j)
    a = -gamma_R
    b = -(1.0 - gamma_R)
    q_xi_r = qexp((a * lr[0], a * lr[1], a * lr[2]))  # (33)
    q_xi_j = qexp((b * lj[0], b * lj[1], b * lj[2]))  # (34)
    return qmul(qmul(qmul(q_r, q_xi_r), q_j), q_xi_j)  # (32)
