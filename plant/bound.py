"""A physical upper bound per throw: could any controller have kept this airframe off the ground?

From physics alone (the airframe's thrust and torque limits, the ESC start-up, perfect
knowledge of the state), :func:`recoverable` says whether *some* control could have
avoided a crash (the sweep's definition, :mod:`plant.ground`: a touchdown faster than
``crash_speed``) within the run.  It is built to be optimistic, never to call a throw
unrecoverable that something could recover; every relaxation below errs that way:

* **thrust**: none before ``t_on`` (the ESCs' start-up, counted from the earliest moment a
  strategy of the class could enable the motors, :data:`CLASS_LAUNCH` /
  :data:`CLASS_IDLE`), then at most ``4 f_max rho(t)`` with the rotors' first-order lag
  from standstill, ``rho = (1 - exp(-(t - t_on) / tau_motor))^2`` (the plant's rotor
  model, :mod:`plant.dynamics`, under a full-speed command; motors already idling
  (spin-when-armed) are taken as already at full speed at the release);
* **attitude**: until torque is available the body rotates torque-free, integrated exactly
  (Euler's equations, RK4); from then on the thrust axis's tilt from up shrinks no faster
  than the body can turn: ``|dtheta/dt| <= |Omega| <= |J Omega| / J_min`` and ``|d(J Omega)/dt|
  <= tau_max``, the largest torque norm the four rotors give (a vertex of the thrust box),
  as if all of that rate pointed the right way from the first instant and full torque came
  with the first thrust;
* **vertical motion**: the vertical thrust is at most ``F cos(theta)`` of that best tilt
  (none when pointing down), applied in full at every instant (full braking: with more
  upward force at every height the vehicle is higher and slower at each height, so no
  other control touches down slower); the drag helps by at most ``d_max (|v_z| + v_h0)``
  while descending (``v_h0`` the horizontal speed at the release) and is ignored while
  climbing (it would lower the apex);
* **the ground**: only the vertical speed at touchdown is compared with ``crash_speed``
  (the sweep's test takes the full speed and the tilt too), and a throw whose best case
  has not reached the ground by the end of the run counts as recoverable (the sweep sees
  no crash there either).

A bound that a contender beats is wrong: ``tests/flightlog/test_sweep_bound.py`` flies many
contenders over low and high releases, fast and slow ESCs, and checks none does.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import numpy.typing as npt

from controller.jit import jit
from controller.params import Airframe, G
from controller.quaternion import Quat, Vec3, qmul, rotate

Array = npt.NDArray[np.float64]

CLASS_LAUNCH = 0
"""Motors stopped in the hand, enabled at a launch detection: the ESC start-up counts from
the start of the push (no detection can come earlier: the paper's controller, a throw mode
with its motors stopped while waiting)."""
CLASS_IDLE = 1
"""Motors idling from the hand (spin-when-armed, ArduPilot ``THROW_MOT_START = 1``): the
start-up was paid in the hand, full thrust is available from the release."""
CLASSES = {"launch": CLASS_LAUNCH, "idle": CLASS_IDLE}

DT = 1e-3
"""[s] integration step of the bound (the plant's own physics step)."""


def max_torque(airframe: Airframe) -> float:
    """Largest torque norm [N m] the rotors can give: the torque is linear in the rotor
    thrusts, so its norm is largest at a vertex of the box ``[0, f_max]^4``."""
    A = airframe.allocation_matrix()[:3]  # (tau_x, tau_y, tau_z) rows of (42)
    best = 0.0
    for corner in itertools.product((0.0, airframe.f_max), repeat=4):
        best = max(best, float(np.linalg.norm(A @ np.asarray(corner))))
    return best


@jit
def _euler(j: Vec3, w: Vec3) -> Vec3:
    """Torque-free ``Omega_dot = -J^-1 (Omega x J Omega)``."""
    hx, hy, hz = j[0] * w[0], j[1] * w[1], j[2] * w[2]
    return (
        -(w[1] * hz - w[2] * hy) / j[0],
        -(w[2] * hx - w[0] * hz) / j[1],
        -(w[0] * hy - w[1] * hx) / j[2],
    )


@jit
def _qdot(q: Quat, w: Vec3) -> Quat:
    d = qmul(q, (0.0, w[0], w[1], w[2]))
    return (0.5 * d[0], 0.5 * d[1], 0.5 * d[2], 0.5 * d[3])


@jit
def _free_rotation(q: Quat, w: Vec3, j: Vec3, duration: float, dt: float) -> tuple[Quat, Vec3]:
    """Attitude and body rate after ``duration`` [s] of torque-free rotation (RK4)."""
    n = math.ceil(duration / dt - 1e-9) if duration > 0.0 else 0
    h = duration / n if n > 0 else 0.0
    for _ in range(n):
        k1w, k1q = _euler(j, w), _qdot(q, w)
        w2 = (w[0] + 0.5 * h * k1w[0], w[1] + 0.5 * h * k1w[1], w[2] + 0.5 * h * k1w[2])
        q2 = (q[0] + 0.5 * h * k1q[0], q[1] + 0.5 * h * k1q[1], q[2] + 0.5 * h * k1q[2],
              q[3] + 0.5 * h * k1q[3])  # fmt: skip
        k2w, k2q = _euler(j, w2), _qdot(q2, w2)
        w3 = (w[0] + 0.5 * h * k2w[0], w[1] + 0.5 * h * k2w[1], w[2] + 0.5 * h * k2w[2])
        q3 = (q[0] + 0.5 * h * k2q[0], q[1] + 0.5 * h * k2q[1], q[2] + 0.5 * h * k2q[2],
              q[3] + 0.5 * h * k2q[3])  # fmt: skip
        k3w, k3q = _euler(j, w3), _qdot(q3, w3)
        w4 = (w[0] + h * k3w[0], w[1] + h * k3w[1], w[2] + h * k3w[2])
        q4 = (q[0] + h * k3q[0], q[1] + h * k3q[1], q[2] + h * k3q[2], q[3] + h * k3q[3])
        k4w, k4q = _euler(j, w4), _qdot(q4, w4)
        h6 = h / 6.0
        w = (
            w[0] + h6 * (k1w[0] + 2.0 * k2w[0] + 2.0 * k3w[0] + k4w[0]),
            w[1] + h6 * (k1w[1] + 2.0 * k2w[1] + 2.0 * k3w[1] + k4w[1]),
            w[2] + h6 * (k1w[2] + 2.0 * k2w[2] + 2.0 * k3w[2] + k4w[2]),
        )
        qn = (
            q[0] + h6 * (k1q[0] + 2.0 * k2q[0] + 2.0 * k3q[0] + k4q[0]),
            q[1] + h6 * (k1q[1] + 2.0 * k2q[1] + 2.0 * k3q[1] + k4q[1]),
            q[2] + h6 * (k1q[2] + 2.0 * k2q[2] + 2.0 * k3q[2] + k4q[2]),
            q[3] + h6 * (k1q[3] + 2.0 * k2q[3] + 2.0 * k3q[3] + k4q[3]),
        )
        s = 1.0 / math.sqrt(qn[0] ** 2 + qn[1] ** 2 + qn[2] ** 2 + qn[3] ** 2)
        q = (qn[0] * s, qn[1] * s, qn[2] * s, qn[3] * s)
    return q, w


@jit
def best_case(z0: float, v0: Vec3, q0: Quat, w0: Vec3, j: Vec3, mass: float, f_total: float,
              tau_max: float, tau_motor: float, drag_max: float, t_on: float, horizon: float,
              crash_speed: float, dt: float) -> tuple[bool, float]:  # fmt: skip
    """``(recoverable, best touchdown vertical speed [m/s] or NaN)`` of one release.

    Times from the release: thrust from ``t_on`` (may be negative: the rotors started in the
    hand), torque from ``max(t_on, 0)``; ``horizon`` [s] the rest of the run.  The module
    docstring lists the relaxations.
    """
    t_rot = max(t_on, 0.0)
    q_on, w_on = _free_rotation(q0, w0, j, min(t_rot, horizon), dt)
    cos0 = min(max(rotate(q_on, (0.0, 0.0, 1.0))[2], -1.0), 1.0)
    theta_on = math.acos(cos0)
    l_on = math.sqrt((j[0] * w_on[0]) ** 2 + (j[1] * w_on[1]) ** 2 + (j[2] * w_on[2]) ** 2)
    j_min = min(j[0], min(j[1], j[2]))
    vh = math.hypot(v0[0], v0[1])
    z, vz = z0, v0[2]
    t = 0.0
    while t < horizon:
        # the vertical acceleration bound at (t, vz), full braking
        up = 0.0
        if t > t_on:
            s = t - t_rot
            theta = max(0.0, theta_on - (l_on * s + 0.5 * tau_max * s * s) / j_min)
            lag = 1.0 - math.exp(-(t - t_on) / tau_motor) if tau_motor > 0.0 else 1.0
            up = f_total * lag * lag * max(math.cos(theta), 0.0)
            if vz >= 0.0 and up >= mass * G and theta == 0.0:
                return True, math.nan  # climbing, upright, thrust to spare: it can hover
        if vz < 0.0:
            up += drag_max * (-vz + vh)
        a = up / mass - G
        # semi-implicit Euler on the vertical channel, touchdown interpolated in the step
        vz_n = vz + a * dt
        z_n = z + vz_n * dt
        if z_n <= 0.0:
            return bool(-vz_n <= crash_speed), -vz_n
        z, vz = z_n, vz_n
        t += dt
    return True, math.nan


def recoverable(airframe: Airframe, z0: float, v0: Vec3, q0: Quat, w0: Vec3, t_on: float,
                horizon: float, crash_speed: float = 2.0) -> tuple[bool, float]:  # fmt: skip
    """:func:`best_case` of one release with ``airframe``'s limits (see the module docstring).

    ``z0`` [m], ``v0`` world velocity [m/s], ``q0`` attitude (w, x, y, z), ``w0`` body rate
    [rad/s] at the release; ``t_on`` [s] from the release to the first thrust; ``horizon``
    [s] from the release to the end of the run.
    """
    a = airframe
    return best_case(
        float(z0), tuple(float(c) for c in v0), tuple(float(c) for c in q0),  # type: ignore[arg-type]
        tuple(float(c) for c in w0), tuple(float(c) for c in a.inertia),  # type: ignore[arg-type]
        a.mass, 4.0 * a.f_max, max_torque(a), a.tau_motor, max(a.drag), float(t_on),
        float(horizon), float(crash_speed), DT,
    )  # fmt: skip
