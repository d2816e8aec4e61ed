"""Unit-quaternion algebra, paper eqs. (1)-(3) and (5), compiled with numba.

Conventions (SPEC section 1): scalar first ``(w, x, y, z)``, Hamilton product,
``q`` maps body vectors to the world, ``v_world = q (x) v_body (x) q*``.

Every function takes and returns plain tuples of floats (``Quat`` is a 4-tuple,
``Vec3`` a 3-tuple).  Tuples live on the stack inside compiled code, so the
controller's ~30 quaternion operations per tick allocate nothing; the same
functions are callable from Python (tests compare them with scipy's
``Rotation``).  The array helpers at the end (Euler angles for plots) loop the
scalar functions over ``(N, 4)`` arrays.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit

Quat = tuple[float, float, float, float]
Vec3 = tuple[float, float, float]
FloatArray = npt.NDArray[np.float64]

IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


@jit
def qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product ``a (x) b``."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@jit
def qconj(q: Quat) -> Quat:
    """Conjugate ``q*`` (the inverse of a unit quaternion)."""
    return (q[0], -q[1], -q[2], -q[3])


@jit
def qneg(q: Quat) -> Quat:
    """``-q``: the same rotation, taken the other way round (Remark 1)."""
    return (-q[0], -q[1], -q[2], -q[3])


@jit
def qnorm(q: Quat) -> float:
    """Euclidean norm of the four components."""
    return math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


@jit
def qnormalize(q: Quat) -> Quat:
    """``q / |q|``; the caller guarantees ``|q| > 0``."""
    n = qnorm(q)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


@jit
def qpositive(q: Quat) -> Quat:
    """The representative of ``q`` with a non-negative scalar part (the short way)."""
    if q[0] < 0.0:
        return (-q[0], -q[1], -q[2], -q[3])
    return q


@jit
def rotate(q: Quat, v: Vec3) -> Vec3:
    """``q (x) v (x) q*`` for a unit ``q``: a body vector expressed in the world."""
    w, x, y, z = q
    # t = 2 (q_vec x v); v' = v + w t + q_vec x t  (expanded Hamilton sandwich)
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    return (
        v[0] + w * tx + (y * tz - z * ty),
        v[1] + w * ty + (z * tx - x * tz),
        v[2] + w * tz + (x * ty - y * tx),
    )


@jit
def qln(q: Quat) -> Vec3:
    """Quaternion logarithm (3): ``(q_vec/|q_vec|) arccos(q0)``, zero at ``|q_vec| = 0``.

    The angle is computed as ``atan2(|q_vec|, q0)``, which equals ``arccos(q0)``
    for a unit quaternion but keeps full precision near the identity and near
    ``-1`` (where ``arccos`` loses half the digits); ``atan2(n, q0)/n`` has a
    smooth limit ``1/q0`` as ``n -> 0``, so no small-angle special case is needed.
    """
    n = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n == 0.0:
        return (0.0, 0.0, 0.0)
    k = math.atan2(n, q[0]) / n
    return (k * q[1], k * q[2], k * q[3])


@jit
def qexp(v: Vec3) -> Quat:
    """Exponential of a pure quaternion ``v`` (inverse of :func:`qln` on unit quaternions)."""
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if n < 1e-8:
        s = 1.0 - n * n / 6.0  # sin(n)/n, Taylor to the rounding of float64
    else:
        s = math.sin(n) / n
    return (math.cos(n), s * v[0], s * v[1], s * v[2])


@jit
def qpow(q: Quat, p: float) -> Quat:
    """``q^p = exp(p ln q)``; follows ``q``'s sign, so ``q^p != (-q)^p`` in general."""
    v = qln(q)
    return qexp((p * v[0], p * v[1], p * v[2]))


@jit
def axis_angle(q: Quat) -> Vec3:
    """Rotation vector ``2 ln q`` (2): axis times angle, angle in ``[0, 2 pi]`` rad."""
    v = qln(q)
    return (2.0 * v[0], 2.0 * v[1], 2.0 * v[2])


@jit
def rotation_angle(q: Quat) -> float:
    """``||2 ln q||`` [rad] in ``[0, 2 pi)``; 0 when ``|q_vec| = 0`` as in (3), even for -1."""
    n = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if n == 0.0:
        return 0.0
    return 2.0 * math.atan2(n, q[0])


@jit
def from_axis_angle(v: Vec3) -> Quat:
    """Unit quaternion ``exp(v/2)`` (1) of a rotation vector ``v`` [rad]."""
    return qexp((0.5 * v[0], 0.5 * v[1], 0.5 * v[2]))


@jit
def shortest_arc(u: Vec3, v: Vec3, fallback_axis: Vec3) -> Quat:
    """Unit quaternion of the shortest rotation taking unit vector ``u`` onto ``v`` (29).

    ``(29)`` as printed, ``sqrt((1+d)/2) + (u x v)/|u x v| sqrt((1-d)/2)`` with
    ``d = u.v``, equals ``(1 + d, u x v)`` normalised; that form is used, with
    ``1 + d`` rewritten for ``d < 0`` so it stays accurate when ``u`` is within
    1e-9 of ``-v``.  Exactly opposite vectors have no
    unique axis: the rotation is then pi about ``fallback_axis`` (made orthogonal
    to ``u``).  ``u`` and ``v`` must be unit vectors.
    """
    cx = u[1] * v[2] - u[2] * v[1]
    cy = u[2] * v[0] - u[0] * v[2]
    cz = u[0] * v[1] - u[1] * v[0]
    d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    c2 = cx * cx + cy * cy + cz * cz
    if c2 > 0.0:
        # (cos(h), sin(h) c/|c|) with h half the angle is (1 + d, c) normalised; for
        # d < 0, 1 + d = |c|^2 / (1 - d) exactly (unit vectors), which keeps every
        # digit near d = -1 where 1 + d would cancel.  No trigonometry needed.
        w = 1.0 + d if d >= 0.0 else c2 / (1.0 - d)
        k = 1.0 / math.sqrt(w * w + c2)
        return (w * k, cx * k, cy * k, cz * k)
    if d > 0.0:
        return (1.0, 0.0, 0.0, 0.0)
    # Opposite: pi about the fallback axis projected orthogonal to u.
    k = fallback_axis[0] * u[0] + fallback_axis[1] * u[1] + fallback_axis[2] * u[2]
    ax = fallback_axis[0] - k * u[0]
    ay = fallback_axis[1] - k * u[1]
    az = fallback_axis[2] - k * u[2]
    na = math.sqrt(ax * ax + ay * ay + az * az)
    if na < 1e-12:  # fallback parallel to u: any orthogonal axis will do
        if abs(u[0]) < 0.9:
            ax, ay, az = 0.0, u[2], -u[1]
        else:
            ax, ay, az = -u[2], 0.0, u[0]
        na = math.sqrt(ax * ax + ay * ay + az * az)
    return (0.0, ax / na, ay / na, az / na)


@jit
def euler_zyx(q: Quat) -> Vec3:
    """ZYX Euler angles ``(roll, pitch, yaw)`` [rad] of ``q`` (for plots only).

    ``q = Rz(yaw) Ry(pitch) Rx(roll)``; pitch in ``[-pi/2, pi/2]``, roll and yaw in
    ``(-pi, pi]``.
    """
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = 2.0 * (w * y - z * x)
    sp = min(1.0, max(-1.0, sp))
    pitch = math.asin(sp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


@jit
def _euler_rows(qs: FloatArray) -> FloatArray:
    out = np.empty((qs.shape[0], 3))
    for i in range(qs.shape[0]):
        r, p, y = euler_zyx((qs[i, 0], qs[i, 1], qs[i, 2], qs[i, 3]))
        out[i, 0] = r
        out[i, 1] = p
        out[i, 2] = y
    return out


def euler_zyx_array(qs: npt.ArrayLike, unwrap: bool = False) -> FloatArray:
    """ZYX Euler angles of an ``(N, 4)`` quaternion series, ``(N, 3)`` = roll, pitch, yaw [rad].

    With ``unwrap=True`` roll and yaw are unwrapped along the series (``np.unwrap``),
    removing the +-pi jumps that the paper's Figs. 14 and 23 show as
    "discontinuities"; pitch is left as is (it has no jumps, only a fold at +-pi/2).
    """
    arr = np.ascontiguousarray(qs, dtype=np.float64).reshape(-1, 4)
    angles = _euler_rows(arr)
    if unwrap and len(angles) > 1:
        angles[:, 0] = np.unwrap(angles[:, 0])
        angles[:, 2] = np.unwrap(angles[:, 2])
    return angles
