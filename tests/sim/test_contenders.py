"""Throw-mode contenders: state machines on constructed inputs, closed-loop throws, estimator.

Thresholds are the projects' documented ones (ArduPilot's Throw Mode page and
THROW_* parameters, PX4's throw-launch guide and COM_THROW_SPEED); the estimator
is checked against the closed form of a double integrator.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import ardrone2
from plant.builtin import paper_test_1
from plant.scenario import Scenario
from sim import simulate, simulate_batch
from sim.contenders import ArduPilotThrow, Px4Throw
from sim.contenders import layout as C
from sim.contenders.ardupilot import height_done, throw_detected, uprighting_done
from sim.contenders.control import heading, mix_attitude_first, tilt_error
from sim.contenders.estimator import nav_fix, nav_predict, nav_state
from sim.contenders.px4 import px4_launch_state
from sim.contenders.tick import contender_state

G = 9.81
LEVEL = (1.0, 0.0, 0.0, 0.0)
FREE = (0.0, 0.0, 0.0)  # specific force in free fall
ZERO = (0.0, 0.0, 0.0)


def _state() -> np.ndarray:
    return contender_state(0.0, 0.0)


def _detect_sequence(cp: np.ndarray, v0: tuple[float, float, float], nav_ok: bool = True,
                     dt: float = 0.005, n: int = 120) -> float | None:  # fmt: skip
    """Feed a ballistic flight from velocity ``v0`` (free fall); time of detection or None."""
    cs = _state()
    for k in range(n):
        t = k * dt
        v = (v0[0], v0[1], v0[2] - G * t)
        if throw_detected(cp, cs, t, FREE, ZERO, LEVEL, G, v, nav_ok):
            return t
    return None


def test_ardupilot_detects_a_throw_after_a_2_5_m_s_drop_in_vertical_speed() -> None:
    cp = ArduPilotThrow().pack()
    t = _detect_sequence(cp, (4.0, 0.0, 4.0))  # 5.66 m/s, climbing
    assert t is not None
    # candidate at t = 0 (vz = 4), confirmed once vz has lost 2.5 m/s: 0.255 s, a tick later
    assert 2.5 / G < t <= 2.5 / G + 0.006


def test_ardupilot_needs_5_m_s_and_a_climb() -> None:
    cp = ArduPilotThrow().pack()
    assert _detect_sequence(cp, (3.0, 0.0, 3.9)) is None  # 4.92 m/s: below the 5 m/s speed
    assert _detect_sequence(cp, (3.0, 0.0, 4.1)) is not None  # 5.08 m/s
    assert _detect_sequence(cp, (6.0, 0.0, 0.3)) is None  # fast, but not climbing 0.5 m/s
    # the source's reading (free fall OR speed): a slow throw in free fall is detected
    src = ArduPilotThrow(speed_gate="source").pack()
    assert _detect_sequence(src, (3.0, 0.0, 3.9)) is not None


def test_ardupilot_needs_a_position_and_free_fall() -> None:
    cp = ArduPilotThrow().pack()
    assert _detect_sequence(cp, (4.0, 0.0, 4.0), nav_ok=False) is None  # "requires GPS"
    cs = _state()
    held = (0.0, 0.0, G)  # still pushed by the hand: 1 g of specific force
    hits = [throw_detected(cp, cs, k * 0.005, held, ZERO, LEVEL, G, (4.0, 0.0, 4.0 - k * 0.05),
                           True) for k in range(100)]  # fmt: skip
    assert not any(hits)


def test_ardupilot_drop_type() -> None:
    drop = ArduPilotThrow(THROW_TYPE=1).pack()
    assert _detect_sequence(drop, (4.0, 0.0, 4.0)) is None  # climbing: not a drop
    assert _detect_sequence(drop, (0.0, 0.0, -5.5)) is not None
    # the 2026 drop gate: no position needed; body |a| below 0.5 g + 0.06 m w^2
    newer = ArduPilotThrow(THROW_TYPE=1, setting="2026").pack()
    assert _detect_sequence(newer, (0.0, 0.0, -0.6), nav_ok=False) is not None
    cs = _state()
    spin = (0.0, 0.0, 12.0)  # 12 rad/s: the ceiling is 0.5 g + 8.64 m/s^2 = 13.5 m/s^2
    inflated = (0.0, 12.0, 0.0)  # centripetal 12 m/s^2 in the body, world-vertical part 0
    seen = [throw_detected(newer, cs, k * 0.005, inflated, spin, LEVEL, G,
                           (0.0, 0.0, -0.6 - G * k * 0.005), False) for k in range(80)]  # fmt: skip
    assert any(seen)


def test_ardupilot_stage_exits() -> None:
    classic, newer = ArduPilotThrow().pack(), ArduPilotThrow(setting="2026").pack()
    cs = _state()
    cs[C.CS_T_STAGE] = 0.0
    tilt = lambda deg: (math.cos(math.radians(deg) / 2), math.sin(math.radians(deg) / 2), 0.0, 0.0)  # noqa: E731
    assert uprighting_done(classic, cs, 0.1, tilt(29.0))
    assert not uprighting_done(classic, cs, 0.1, tilt(31.0))
    assert not uprighting_done(newer, cs, 0.1, tilt(29.0))  # 2026: 5 deg, or 30 deg after 2 s
    assert uprighting_done(newer, cs, 0.1, tilt(4.0))
    assert uprighting_done(newer, cs, 2.1, tilt(29.0))
    assert uprighting_done(newer, cs, 3.1, tilt(170.0))  # the 3 s timeout
    cs[C.CS_TARGET + 2] = 5.0
    assert height_done(classic, cs, 0.1, 4.6, -3.0)  # within 0.5 m
    assert not height_done(classic, cs, 0.1, 4.4, 0.0)
    assert not height_done(newer, cs, 0.1, 4.6, -3.0)  # and slower than 0.5 m/s ...
    assert height_done(newer, cs, 2.1, 4.6, -3.0)  # ... or 2 s in the stage


def test_px4_states() -> None:
    cp = Px4Throw().pack()
    cs = _state()
    assert px4_launch_state(cp, cs, 0.0, (3.0, 0.0, 3.9)) == C.ST_WAITING  # 4.92 m/s
    assert px4_launch_state(cp, cs, 0.1, (3.0, 0.0, 4.1)) == C.ST_SPOOL  # 5.08 m/s: detected
    assert px4_launch_state(cp, cs, 0.2, (3.0, 0.0, 0.01)) == C.ST_SPOOL  # still climbing
    assert px4_launch_state(cp, cs, 0.3, (3.0, 0.0, -0.01)) == C.ST_UPRIGHT  # falling: motors


def test_shortest_tilt_error_and_heading() -> None:
    q_inv = (0.0, 1.0, 0.0, 0.0)  # upside down (pi about x)
    e = tilt_error(q_inv, (0.0, 0.0, 1.0))
    assert math.isclose(float(np.linalg.norm(e)), math.pi, rel_tol=1e-9)
    yaw = 0.7
    q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    tilt30 = (math.cos(0.26), math.sin(0.26), 0.0, 0.0)
    from controller.quaternion import qmul

    assert math.isclose(heading(qmul(q, tilt30)), yaw, abs_tol=1e-9)


def test_mixer_keeps_roll_at_full_collective() -> None:
    from controller import ControllerParams
    from controller import layout as L

    p = ControllerParams().pack()
    f = mix_attitude_first(p, (0.2, 0.0, 0.0), p[L.P_FMAX])
    tau_x = sum(y * fi for (x, y), fi in zip(ControllerParams().airframe.motor_xy, f, strict=True))
    assert math.isclose(tau_x, 0.2, rel_tol=1e-9)  # the thrust gave way, not the torque
    assert max(f) <= p[L.P_FMOTOR] + 1e-12 and min(f) >= 0.0


def test_dead_reckoning_drifts_as_the_closed_form() -> None:
    """A constant accelerometer error b: v = b t and p = b t^2 / 2, exactly; a fix corrects it."""
    cs = _state()
    b, dt, n = 0.3, 0.005, 400
    for _ in range(n):
        nav_predict(cs, LEVEL, (b, -b / 2, G), dt, 0.5)
    x, _, vx, vy = nav_state(cs)
    t = n * dt
    assert math.isclose(vx, b * t, rel_tol=1e-12) and math.isclose(vy, -b * t / 2, rel_tol=1e-12)
    assert math.isclose(x, b * t * t / 2, rel_tol=1e-9)
    cp = ArduPilotThrow().pack()  # 5 Hz fixes of the truth (at rest at the origin)
    for _ in range(25):
        nav_fix(cs, cp, np.array([0.0, 0.0, 0.0, 0.0]))
        for _ in range(40):
            nav_predict(cs, LEVEL, (0.0, 0.0, G), dt, 0.5)
    x2, _, vx2, _ = nav_state(cs)
    assert abs(vx2) < 0.05 and abs(x2) < 0.5 * abs(x)


def _throw(speed: float, height: float = 2.5, duration: float = 9.0) -> Scenario:
    """A gentle vertical-ish throw: level, no spin, ``speed`` at release; slow lift."""
    base = paper_test_1()
    acc = 2 * speed / 0.3  # sin^2 push: v = acc T / 2
    hand = dataclasses.replace(base.hand, t_grab=0.5, t_lift=2.0, t_push=3.0, push_duration=0.3,
                               push_acc=acc, push_direction=(0.3, 0.0, 1.0), spin=(0.0, 0.0, 1.0),
                               release_height=height, hold_attitude=(1.0, 0.0, 0.0, 0.0),
                               spin_time=0.0)  # fmt: skip
    return base.replace(
        hand=hand, duration=duration, pilot=dataclasses.replace(base.pilot, t_land=99.0)
    )


GENTLE = [ArduPilotThrow(), ArduPilotThrow(setting="2026"), Px4Throw()]


@pytest.mark.parametrize("contender", GENTLE, ids=["ardupilot", "ardupilot-2026", "px4"])
def test_each_contender_recovers_a_gentle_throw(contender: ArduPilotThrow | Px4Throw) -> None:
    # quick ESCs: the ardrone2's 1.0 s start-up (calibrated to the paper's Fig. 6) would let
    # PX4, which starts the motors at the apex, fall 5 m first; this test is about the
    # contenders' stages, not about the AR.Drone's ESCs
    quick = dataclasses.replace(ardrone2(), esc_startup=0.3)
    r = simulate(_throw(7.5, height=3.0), contender=contender, gps=True, plant_airframe=quick)
    o = r.outcome
    assert o.category == "recovered and flew on", o.summary()
    stages = [s for _, s, _ in r.stage_changes()]
    assert stages[0] == C.ST_WAITING and C.ST_HOLD in stages
    assert stages == sorted(stages)  # stage by stage, never back
    # holding: level, slow, near where it stopped, at the end
    end = r.plant_frame().iloc[-1]
    assert abs(end["vz"]) < 0.3 and math.hypot(end["vx"], end["vy"]) < 0.5


def test_ardupilot_no_throw_detected_below_5_m_s() -> None:
    """A 4 m/s throw from 1.5 m: the motors stay off and it falls (ArduPilot's documentation)."""
    r = simulate(_throw(4.0, height=1.5), contender=ArduPilotThrow(), gps=True)
    assert r.outcome.category == "no launch detected", r.outcome.summary()
    assert r.outcome.t_thrust is None


def test_px4_no_throw_detected_below_5_m_s() -> None:
    """A 4 m/s throw: PX4 sees no throw while it climbs ("if this speed is not achieved ...
    motors off").  Its detector watches the speed whatever its direction, though: falling
    faster than 5 m/s later (1.27 m below the apex) counts, and the motors start then."""
    r = simulate(_throw(4.0, height=1.5), contender=Px4Throw(), gps=True)
    t_detect = next(t for t, s, _ in r.stage_changes() if s == C.ST_SPOOL)
    k = int(np.searchsorted(r.trace.time, t_detect))
    pf = r.plant_frame()
    assert pf["vz"].iloc[k] < -4.7  # detected on the way down, at about 5 m/s
    assert (pf["t"].iloc[:k] >= r.outcome.t_release).any()
    assert r.outcome.t_launch is not None and r.outcome.t_launch >= t_detect


def test_ardupilot_without_gps_never_starts() -> None:
    r = simulate(_throw(7.5, height=3.0), contender=ArduPilotThrow(), gps=False)
    assert r.outcome.category == "no launch detected"


def test_contender_outcome_is_the_same_alone_or_in_a_batch() -> None:
    scs = [_throw(v, height=h) for v, h in ((7.5, 3.0), (6.0, 2.5), (4.0, 1.5))]
    for c in (ArduPilotThrow(), Px4Throw()):
        table = simulate_batch(scs, seed=5, contender=c, gps=[True, False, True])
        for i, (s, g) in enumerate(zip(scs, (True, False, True), strict=True)):
            one = simulate_batch(s, seed=5, indices=[i], contender=c, gps=g)[0]
            np.testing.assert_array_equal(one, table[i])


def test_rate_loop_tuning_step_response() -> None:
    """The tuning's check (sim.contenders.control): a 1 rad/s roll-rate step in hover, on the
    plant (rotor lag, 200 Hz ticks), settles within 0.3 s with less than 15 % overshoot."""
    from controller import ControllerParams
    from controller import layout as L
    from plant import layout as X
    from plant.dynamics import MODE_FLIGHT, rk4_step, scratch
    from plant.params import pack_airframe
    from sim.contenders.control import motor_commands, rate_torque

    params = ControllerParams()
    p, pp, cp = params.pack(), pack_airframe(params.airframe), ArduPilotThrow().pack()
    cs = _state()
    x = np.zeros(X.N_X)
    x[X.X_Q] = 1.0
    hover = p[L.P_MASS] * p[L.P_G]
    x[X.X_M : X.X_M + 4] = math.sqrt(hover / 4 / p[L.P_KF])
    work = scratch()
    wx, cmd = [], (0.0, 0.0, 0.0, 0.0)
    for k in range(600):  # 0.6 s at 1 kHz, the controller every 5 steps
        if k % 5 == 0:
            w = (x[X.X_W], x[X.X_W + 1], x[X.X_W + 2])
            tau = rate_torque(p, cp, cs, (1.0, 0.0, 0.0), w, 0.005 if k else 0.0, True)
            cmd = motor_commands(p, tau, hover)[1]
            wx.append(w[0])
        rk4_step(pp, x, cmd, 0.001, MODE_FLIGHT, work)
    wx_a = np.asarray(wx)
    assert wx_a.max() < 1.15
    settled = np.flatnonzero(np.abs(wx_a - 1.0) > 0.05)
    assert settled[-1] * 0.005 < 0.3
