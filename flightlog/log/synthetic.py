"""Kinematic synthetic throws: canonical IMU + attitude series without a plant.

These are *inputs*, not simulations: the attitude is integrated exactly from a
piecewise body-rate profile and the accelerometer reads the specific force a
rigid body with that attitude would feel in each phase (resting, grabbed and
pushed, free fall, recovering under thrust, hovering).  They exercise the
controller's launch detection, free-fall detection and handover without any
closed loop, for tests and benchmarks; closed-loop throws come from the plant.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller.jit import jit
from controller.params import G
from controller.quaternion import axis_angle, from_axis_angle, qconj, qmul, rotate

FloatArray = npt.NDArray[np.float64]


@jit
def _integrate(q0: FloatArray, w: FloatArray, dt: float) -> FloatArray:
    """Attitude under constant-per-sample body rates ``w`` (N, 3): exact exponential steps."""
    out = np.empty((w.shape[0], 4))
    q = (q0[0], q0[1], q0[2], q0[3])
    for i in range(w.shape[0]):
        for k in range(4):
            out[i, k] = q[k]
        q = qmul(q, from_axis_angle((w[i, 0] * dt, w[i, 1] * dt, w[i, 2] * dt)))
    return out


@jit
def _to_body(q: FloatArray, v: FloatArray) -> FloatArray:
    """World vectors ``v`` (N, 3) in the body frames ``q`` (N, 4)."""
    out = np.empty((q.shape[0], 3))
    for i in range(q.shape[0]):
        r = rotate((q[i, 0], -q[i, 1], -q[i, 2], -q[i, 3]), (v[i, 0], v[i, 1], v[i, 2]))
        out[i, 0], out[i, 1], out[i, 2] = r
    return out


def synthetic_throw(
    rate: float = 1000.0,
    t_ground: float = 2.0,
    t_push: float = 0.3,
    push_acc: float = 25.0,
    t_fall: float = 0.8,
    spin: tuple[float, float, float] = (0.0, 0.0, 6.0),
    t_recover: float = 0.6,
    t_hover: float = 3.0,
    noise: float = 0.0,
    seed: int = 0,
) -> pd.DataFrame:
    """One throw as a canonical CSV frame (``t, acc_*, gyro_*, q_*``).

    Phases: level on the ground; pushed upward with ``push_acc`` [m/s^2] of
    specific force (above the launch threshold 2 g) while spinning up to
    ``spin`` [rad/s]; free fall (specific force 0) spinning at ``spin``;
    a constant-rate rotation back to level under thrust ``g`` along body z;
    hover.  ``noise`` adds white noise [m/s^2, rad/s] to acc and gyro.
    """
    dt = 1.0 / rate
    n = [round(x * rate) for x in (t_ground, t_push, t_fall, t_recover, t_hover)]
    N = sum(n)
    w = np.zeros((N, 3))
    i0 = n[0]
    ramp = np.linspace(0.0, 1.0, n[1])[:, None] * np.asarray(spin)[None, :]
    w[i0 : i0 + n[1]] = ramp
    w[i0 + n[1] : i0 + n[1] + n[2]] = spin
    q = _integrate(np.array([1.0, 0.0, 0.0, 0.0]), w, dt)
    # recovery: constant body rate taking the end-of-fall attitude back to level
    i_rec = i0 + n[1] + n[2]
    wl = w[i_rec - 1] * dt
    q_end = qmul(tuple(q[i_rec - 1]), from_axis_angle((wl[0], wl[1], wl[2])))  # type: ignore[arg-type]
    if q_end[0] < 0:
        q_end = (-q_end[0], -q_end[1], -q_end[2], -q_end[3])
    rot = np.asarray(axis_angle(qconj(q_end)))  # body-frame rotation to identity
    w[i_rec : i_rec + n[3]] = rot / (n[3] * dt)
    q[i_rec:] = _integrate(np.asarray(q_end), w[i_rec:], dt)
    world = np.zeros((N, 3))
    world[:i0, 2] = G  # resting: the ground holds it up
    world[i0 : i0 + n[1], 2] = G + push_acc  # pushed upward by the hand
    f_body = _to_body(q, world)  # free fall stays 0
    f_body[i_rec:] = (0.0, 0.0, G)  # thrust along body z
    if noise > 0:
        rng = np.random.default_rng(seed)
        f_body = f_body + rng.normal(0.0, noise, f_body.shape)
        w = w + rng.normal(0.0, noise * 0.1, w.shape)
    t = np.arange(N) * dt
    return pd.DataFrame(
        {
            "t": t,
            "acc_x": f_body[:, 0],
            "acc_y": f_body[:, 1],
            "acc_z": f_body[:, 2],
            "gyro_x": w[:, 0],
            "gyro_y": w[:, 1],
            "gyro_z": w[:, 2],
            "q_w": q[:, 0],
            "q_x": q[:, 1],
            "q_y": q[:, 2],
            "q_z": q[:, 3],
        }
    )


def synthetic_session(duration: float, rate: float = 1000.0, seed: int = 0) -> pd.DataFrame:
    """Throws back to back (each about 10 s, spins varied) filling ``duration`` [s]."""
    rng = np.random.default_rng(seed)
    parts: list[pd.DataFrame] = []
    t0 = 0.0
    k = 0
    while t0 < duration:
        spin = tuple(rng.uniform(-8.0, 8.0, 3))
        df = synthetic_throw(
            rate=rate, t_ground=2.0, t_hover=3.0, spin=spin, noise=0.2, seed=seed + k
        )  # type: ignore[arg-type]
        df["t"] += t0
        parts.append(df)
        t0 = float(df["t"].iloc[-1]) + 1.0 / rate
        k += 1
    out = pd.concat(parts, ignore_index=True)
    return out[out["t"] < duration].reset_index(drop=True)
