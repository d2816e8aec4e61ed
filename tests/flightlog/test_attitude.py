"""The complementary filter: a synthetic throw-like profile, and the AR.Drone bag's own attitude.

Truth is built with scipy's ``Rotation`` (independent of :mod:`controller.quaternion`).
Run ``pytest tests/flightlog/test_attitude.py -k ardrone -s`` to see the RMS figures.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from flightlog.importers import ImportOptions, open_log
from flightlog.log.attitude import FilterGains, accelerometer_trust, estimate_attitude

G = 9.81
RATE = 200.0


def _profile(seed: int = 0, noise: float = 0.02) -> tuple[pd.DataFrame, Rotation, np.ndarray]:
    """Rest, slow hand rotations, a 2.5 g push, two spinning free falls; truth from scipy."""
    phases = [  # (duration s, body rate rad/s, kind)
        (1.0, (0.0, 0.0, 0.0), "rest"),
        (1.0, (1.0, 0.5, 0.3), "rest"),  # turned slowly by hand: gravity only
        (0.5, (0.0, 0.0, 0.0), "rest"),
        (0.3, (0.0, 0.0, 2.0), "push"),
        (0.8, (3.0, -4.0, 6.0), "fall"),
        (1.5, (0.0, 0.0, 0.0), "rest"),
        (0.5, (-5.0, 2.0, 1.0), "fall"),
        (2.0, (0.0, 0.0, 0.0), "rest"),
    ]
    dt = 1.0 / RATE
    w = np.concatenate([np.tile(rate, (round(d * RATE), 1)) for d, rate, _ in phases])
    kind = np.concatenate([[k] * round(d * RATE) for d, _, k in phases])
    steps = Rotation.from_rotvec(w * dt)
    rots = [Rotation.identity()]
    for s in steps[:-1]:
        rots.append(rots[-1] * s)  # body-frame rates: right-multiply
    truth = Rotation.concatenate(rots)
    world_f = np.zeros((len(w), 3))
    world_f[kind == "rest"] = (0.0, 0.0, G)
    world_f[kind == "push"] = (2.0 * G, 0.0, 1.2 * G)  # hand push forward and up: 2.4 g
    acc = truth.inv().apply(world_f)
    rng = np.random.default_rng(seed)
    # the gyro sample i is the rate over [t_i, t_i+1]; the filter averages neighbours
    imu = pd.DataFrame(
        {
            "t": np.arange(len(w)) * dt,
            **{f"acc_{a}": acc[:, k] + rng.normal(0, noise, len(w)) for k, a in enumerate("xyz")},
            **{
                f"gyro_{a}": w[:, k] + rng.normal(0, noise / 2, len(w)) for k, a in enumerate("xyz")
            },
        }
    )
    return imu, truth, kind


def _errors(est: pd.DataFrame, truth: Rotation) -> tuple[np.ndarray, np.ndarray]:
    """Tilt error (angle between the up axes in the body) and full angle error [deg]."""
    r = Rotation.from_quat(est[["q_x", "q_y", "q_z", "q_w"]].to_numpy())
    up_e, up_t = r.inv().apply([0, 0, 1]), truth.inv().apply([0, 0, 1])
    tilt = np.degrees(np.arccos(np.clip(np.sum(up_e * up_t, axis=1), -1, 1)))
    return tilt, np.degrees((truth.inv() * r).magnitude())


def test_trust_falls_to_zero_away_from_g() -> None:
    w = accelerometer_trust([0.0, G, 1.05 * G, 1.2 * G, 1.3 * G, 3 * G, np.nan])
    assert w == pytest.approx([0.0, 1.0, 1.0, 0.5, 0.0, 0.0, 0.0], abs=0.01)


def test_free_fall_and_push_do_not_drag_the_filter() -> None:
    imu, truth, kind = _profile()
    est = estimate_attitude(imu)
    assert np.allclose(np.linalg.norm(est[["q_w", "q_x", "q_y", "q_z"]], axis=1), 1.0)
    tilt, full = _errors(est, truth)
    moving = kind != "rest"
    assert tilt[moving].max() < 2.0  # the gyro carries it through the push and both falls
    assert full.max() < 3.0  # the truth starts at yaw 0 like the filter; yaw only drifts slowly
    # the same filter trusting the accelerometer always is dragged by the push and the falls
    naive = estimate_attitude(imu, FilterGains(tau=0.2, trust_full=10.0, trust_zero=11.0))
    tilt_naive, _ = _errors(naive, truth)
    assert tilt_naive[moving].max() > 20.0


def test_tilt_error_decays_with_tau() -> None:
    n = int(4 * RATE)
    imu = pd.DataFrame(
        {
            "t": np.arange(n) / RATE,
            "acc_x": 0.0,
            "acc_y": 0.0,
            "acc_z": G,
            "gyro_x": 0.0,
            "gyro_y": 0.0,
            "gyro_z": 0.0,
        }
    )
    q0 = Rotation.from_euler("x", 30, degrees=True).as_quat()[[3, 0, 1, 2]]
    for tau in (0.5, 1.0):
        est = estimate_attitude(imu, FilterGains(tau=tau), q0=tuple(q0))
        tilt, _ = _errors(est, Rotation.identity(n))
        i = int(tau * RATE)
        assert tilt[i] == pytest.approx(30.0 * np.exp(-1.0), rel=0.03)  # e-folds in tau
        r = Rotation.from_quat(est[["q_x", "q_y", "q_z", "q_w"]].to_numpy()[-1])
        assert abs(r.as_euler("ZYX", degrees=True)[0]) < 1e-6  # no yaw from the correction


def _ardrone(real_logs: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """IMU and on-board attitude of ``ardrone_imu.bag``, through the ROS 1 importer."""
    log = open_log(real_logs / "ardrone_imu.bag", ImportOptions(progress=False))
    return log["imu"], log["attitude"]


def test_ardrone_bag_against_its_own_attitude(real_logs: Path) -> None:
    imu, att = _ardrone(real_logs)
    assert len(imu) == len(att) == 4308 and np.array_equal(imu["t"], att["t"])
    est = estimate_attitude(imu)
    ref = Rotation.from_quat(att[["q_x", "q_y", "q_z", "q_w"]].to_numpy())
    r = Rotation.from_quat(est[["q_x", "q_y", "q_z", "q_w"]].to_numpy())
    t = imu["t"].to_numpy()
    tilt, _ = _errors(est, ref)
    # full angle with the initial yaw aligned (yaw is gyro-only and drifts)
    yaw0 = ref[0].as_euler("ZYX")[0] - r[0].as_euler("ZYX")[0]
    full = np.degrees((ref.inv() * (Rotation.from_euler("z", yaw0) * r)).magnitude())
    # the same, re-aligning yaw at the start of every 5 s window (short-term accuracy)
    win = []
    for t0 in np.arange(0.0, t[-1], 5.0):
        m = np.flatnonzero((t >= t0) & (t < t0 + 5.0))
        off = (ref[m[0]] * r[m[0]].inv()).as_euler("ZYX")[0]
        win.append(np.degrees((ref[m].inv() * (Rotation.from_euler("z", off) * r[m])).magnitude()))
    windowed = np.concatenate(win)
    # on still parts, against the accelerometer itself (and the bag's attitude, for scale)
    acc = imu[["acc_x", "acc_y", "acc_z"]].to_numpy()
    an = np.linalg.norm(acc, axis=1)
    still = (np.linalg.norm(imu[["gyro_x", "gyro_y", "gyro_z"]], axis=1) < 0.05) & (
        abs(an - 9.7) < 0.3
    )

    def vs_acc(rot: Rotation) -> float:
        up = rot.inv().apply([0, 0, 1])[still]
        ang = np.degrees(np.arccos(np.clip(np.sum(up * acc[still], 1) / an[still], -1, 1)))
        return float(np.sqrt(np.mean(ang**2)))

    fall = (t >= 21.40) & (t <= 21.88)
    rms = {
        "tilt_vs_bag": float(np.sqrt(np.mean(tilt**2))),
        "full_vs_bag_initial_yaw_aligned": float(np.sqrt(np.mean(full**2))),
        "full_vs_bag_yaw_aligned_per_5s": float(np.sqrt(np.mean(windowed**2))),
        "filter_tilt_vs_acc_still": vs_acc(r),
        "bag_tilt_vs_acc_still": vs_acc(ref),
        "tilt_vs_bag_max_in_free_fall": float(tilt[fall].max()),
    }
    print("\nardrone_imu.bag, complementary filter (tau 1 s) vs the bag's orientation [deg]:")
    for k, v in rms.items():
        print(f"  {k:<34} {v:7.2f}")
    assert rms["tilt_vs_bag"] < 12.0
    assert rms["filter_tilt_vs_acc_still"] < 2.0  # the bag's own estimate is off by ~13 deg there
    assert rms["tilt_vs_bag_max_in_free_fall"] < 8.0
    assert rms["full_vs_bag_yaw_aligned_per_5s"] < 25.0
