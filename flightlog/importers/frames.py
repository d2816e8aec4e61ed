"""Frame and rotation conversions applied at the import boundary.

The toolkit's frames are world ENU and body FLU (SPEC section 1); PX4 and many
CSV exports use world NED and body FRD.  The two pairs are related by fixed
rotations, written here as unit quaternions (scalar first):

* ``Q_ENU_NED`` takes NED coordinates to ENU (x and y swapped, z negated):
  a rotation of pi about ``(1, 1, 0)/sqrt(2)``.
* ``Q_FRD_FLU`` takes FLU coordinates to FRD (y and z negated): a rotation of
  pi about x.

An attitude ``q_ned_frd`` (FRD body vectors to NED) becomes
``q_enu_flu = Q_ENU_NED (x) q_ned_frd (x) Q_FRD_FLU``.  The quaternion algebra is
:mod:`controller.quaternion` (one implementation); this module loops it over
``(N, 4)`` arrays.  Euler angles are composed from elementary rotations in the
convention of scipy's ``Rotation.from_euler``: an upper-case sequence is
intrinsic (``"ZYX"`` is yaw, then pitch about the new y, then roll), a
lower-case one extrinsic.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.quaternion import Quat, qmul, rotate

FloatArray = npt.NDArray[np.float64]

_H = math.sqrt(0.5)
Q_ENU_NED: Quat = (0.0, _H, _H, 0.0)
"""NED -> ENU coordinates: pi about (1, 1, 0)/sqrt(2)."""
Q_FRD_FLU: Quat = (0.0, 1.0, 0.0, 0.0)
"""FLU -> FRD coordinates: pi about x."""

FRAMES = {"ENU": "ENU", "FLU": "ENU", "NED": "NED", "FRD": "NED"}
"""Accepted frame names -> the pair they stand for (``ENU`` = ENU/FLU, ``NED`` = NED/FRD)."""


@jit
def _sandwich_rows(left: Quat, qs: FloatArray, right: Quat) -> FloatArray:
    out = np.empty_like(qs)
    for i in range(qs.shape[0]):
        r = qmul(qmul(left, (qs[i, 0], qs[i, 1], qs[i, 2], qs[i, 3])), right)
        for k in range(4):
            out[i, k] = r[k]
    return out


@jit
def _mul_rows(a: FloatArray, b: FloatArray) -> FloatArray:
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        r = qmul((a[i, 0], a[i, 1], a[i, 2], a[i, 3]), (b[i, 0], b[i, 1], b[i, 2], b[i, 3]))
        for k in range(4):
            out[i, k] = r[k]
    return out


@jit
def _rotate_rows(qs: FloatArray, vs: FloatArray, inverse: bool) -> FloatArray:
    out = np.empty((qs.shape[0], 3))
    for i in range(qs.shape[0]):
        q = (qs[i, 0], qs[i, 1], qs[i, 2], qs[i, 3])
        if inverse:
            q = (q[0], -q[1], -q[2], -q[3])
        r = rotate(q, (vs[i, 0], vs[i, 1], vs[i, 2]))
        out[i, 0], out[i, 1], out[i, 2] = r
    return out


def _rows(a: npt.ArrayLike, width: int) -> FloatArray:
    return np.ascontiguousarray(a, dtype=np.float64).reshape(-1, width)


def quat_multiply(a: npt.ArrayLike, b: npt.ArrayLike) -> FloatArray:
    """Row-wise Hamilton product ``a (x) b`` of two ``(N, 4)`` series."""
    return _mul_rows(_rows(a, 4), _rows(b, 4))


def rotate_vectors(q: npt.ArrayLike, v: npt.ArrayLike, inverse: bool = False) -> FloatArray:
    """``q (x) v (x) q*`` row-wise, ``(N, 4)`` and ``(N, 3)`` -> ``(N, 3)``.

    With ``inverse=True`` the conjugate is used: world vectors expressed in the body.
    """
    return _rotate_rows(_rows(q, 4), _rows(v, 3), inverse)


def ned_frd_to_enu_flu(q_ned_frd: npt.ArrayLike) -> FloatArray:
    """``Q_ENU_NED (x) q (x) Q_FRD_FLU`` row-wise: a NED<-FRD attitude as ENU<-FLU, ``(N, 4)``."""
    return _sandwich_rows(Q_ENU_NED, _rows(q_ned_frd, 4), Q_FRD_FLU)


def frd_to_flu(v: npt.ArrayLike) -> FloatArray:
    """Body vectors FRD -> FLU (y and z negated), ``(N, 3)``."""
    out = _rows(v, 3).copy()
    out[:, 1:] *= -1.0
    return out


def ned_to_enu(v: npt.ArrayLike) -> FloatArray:
    """World vectors NED -> ENU (x and y swapped, z negated), ``(N, 3)``."""
    a = _rows(v, 3)
    return np.column_stack([a[:, 1], a[:, 0], -a[:, 2]])


def _axis_quats(axis: str, angles: FloatArray) -> FloatArray:
    half = 0.5 * angles
    out = np.zeros((len(angles), 4))
    out[:, 0] = np.cos(half)
    out[:, 1 + "xyz".index(axis)] = np.sin(half)
    return out


def euler_to_quat(angles: npt.ArrayLike, sequence: str) -> FloatArray:
    """Unit quaternions from Euler angles [rad], ``(N, 3)`` in the order of ``sequence``.

    ``sequence`` is three axis letters as in scipy's ``Rotation.from_euler``:
    upper case intrinsic (``"ZYX"``: ``q = q_z(a0) (x) q_y(a1) (x) q_x(a2)``),
    lower case extrinsic (``"zyx"``: ``q = q_x(a2) (x) q_y(a1) (x) q_z(a0)``).
    The result has a non-negative scalar part.
    """
    if len(sequence) != 3 or not (sequence.isupper() or sequence.islower()):
        raise ValueError(
            f"Euler sequence must be 3 axes, all upper or all lower case: {sequence!r}"
        )
    seq = sequence.lower()
    if any(c not in "xyz" for c in seq) or seq[0] == seq[1] or seq[1] == seq[2]:
        raise ValueError(f"not a valid Euler sequence: {sequence!r}")
    a = _rows(angles, 3)
    parts = [_axis_quats(seq[k], a[:, k]) for k in range(3)]
    if sequence.islower():
        parts.reverse()
    q = quat_multiply(quat_multiply(parts[0], parts[1]), parts[2])
    q[q[:, 0] < 0] *= -1.0
    return q


def normalize_quats(q: npt.ArrayLike) -> tuple[FloatArray, int]:
    """Rows scaled to unit norm; returns the rows and how many were off by more than 1e-3."""
    a = _rows(q, 4)
    n = np.linalg.norm(a, axis=1)
    off = int(np.count_nonzero(np.abs(n - 1.0) > 1e-3))
    with np.errstate(invalid="ignore", divide="ignore"):
        return a / n[:, None], off
