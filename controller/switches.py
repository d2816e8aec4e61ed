"""Continuous switches of section VI, eqs. (35), (38)-(40), (46), and Gamma (9).

Each switch is a tanh step from 0 to 1; "rises" means the argument crossed its
threshold.  (38) and (39) are printed with the wrong sign (they would be 1 while
the vehicle is *not* recovered); SPEC's reading, implemented here, is that they
go to 1 when the error or the rate is *below* its threshold.
"""

from __future__ import annotations

import math

from controller.jit import jit
from controller.quaternion import Vec3


@jit
def free_fall_switch(acc_norm: float, alpha_a: float, beta_a: float) -> float:
    """gamma_a (35): ~1 while ``|a| > alpha_a`` (supported), ~0 in free fall."""
    return 0.5 * (math.tanh(beta_a * (acc_norm - alpha_a)) + 1.0)  # (35)


@jit
def below_switch(x: float, alpha: float, beta: float) -> float:
    """gamma_theta (38) / gamma_Omega (39), SPEC's reading: ~1 while ``x < alpha``."""
    return 0.5 * (math.tanh(beta * (alpha - x)) + 1.0)  # (38), (39)


@jit
def launch_integrand(acc_norm: float, alpha_mu: float, beta_mu: float) -> float:
    """The integrand of (46): ~2 while ``|a| > alpha_mu`` (the toss), ~0 otherwise."""
    return math.tanh(beta_mu * (acc_norm - alpha_mu)) + 1.0  # (46)


@jit
def saturating_integral(integral: float, gain: float) -> float:
    """``tanh(gain * integral)``: gamma_mu (46) and gamma_R (40) from their integrals."""
    return math.tanh(gain * integral)  # (40), (46)


@jit
def spherical_bound(k: Vec3) -> Vec3:
    """Gamma (9): ``k_hat (2/pi) atan(|k|)``, bounded by the unit sphere, limit ``(2/pi) k``."""
    n = math.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])
    if n < 1e-12:
        s = 2.0 / math.pi  # atan(n)/n -> 1
    else:
        s = (2.0 / math.pi) * math.atan(n) / n  # (9)
    return (s * k[0], s * k[1], s * k[2])
