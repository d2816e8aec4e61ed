"""The airframe as the plant needs it: one flat float64 vector per vehicle.

:class:`controller.params.Airframe` is the single description of a quadrotor
(the controller's mixer and the plant's rotors read the same geometry, spin
signs and coefficients); :func:`pack_airframe` lays it out for the compiled
plant (:mod:`plant.layout`), :func:`pack_batch` does so for a sweep's
perturbed airframes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from controller.params import Airframe, G
from plant import layout as X

FloatArray = npt.NDArray[np.float64]

ESC_ARM_FRACTION = 0.01
"""An ESC counts as enabled once its speed command exceeds this fraction of the
rotor speed limit (about 5 rad/s on the AR.Drone).  The controller's (47)
commands ``gamma_mu sqrt(f / k_f)`` with ``gamma_mu`` a tanh of an integral: it
is a denormal-small positive number on the ground, which no real ESC would
take for a start command."""


def pack_airframe(airframe: Airframe) -> FloatArray:
    """The plant parameter vector ``(N_PP,)`` of ``airframe`` (SI units)."""
    a = airframe
    pp = np.zeros(X.N_PP)
    pp[X.PP_MASS] = a.mass
    pp[X.PP_J : X.PP_J + 3] = a.inertia
    pp[X.PP_G] = G
    pp[X.PP_KF] = a.k_f
    pp[X.PP_CTAU] = a.c_tau
    pp[X.PP_WMAX] = a.omega_max
    pp[X.PP_TAU_M] = a.tau_motor
    pp[X.PP_ESC] = a.esc_startup
    pp[X.PP_ESC_ARM] = ESC_ARM_FRACTION * a.omega_max
    pp[X.PP_DRAG : X.PP_DRAG + 3] = a.drag
    pp[X.PP_MXY : X.PP_MXY + 8] = np.asarray(a.motor_xy, dtype=np.float64).ravel()
    pp[X.PP_SPIN : X.PP_SPIN + 4] = a.motor_spin
    pp[X.PP_GYRO_RANGE] = a.gyro_range
    pp[X.PP_ACC_RANGE] = a.acc_range
    pp[X.PP_ALT_MIN], pp[X.PP_ALT_MAX] = a.altimeter_range
    pp[X.PP_ALT_COS_CONE] = math.cos(a.altimeter_cone)
    pp[X.PP_INV_MASS] = 1.0 / a.mass
    pp[X.PP_INV_J : X.PP_INV_J + 3] = 1.0 / np.asarray(a.inertia)
    pp[X.PP_INV_TAU_M] = 1.0 / a.tau_motor
    return pp


def pack_batch(airframes: Sequence[Airframe]) -> FloatArray:
    """``(N, N_PP)``: one row per vehicle."""
    return np.stack([pack_airframe(a) for a in airframes])
