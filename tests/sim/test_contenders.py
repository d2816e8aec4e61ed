"""Throw-mode contenders: state machines on constructed inputs, closed-loop throws, estimator.

Each firmware rule is pinned to its source: ArduPilot master ``2a929aeaf4``
(``ArduCopter/mode_throw.cpp`` = MT, ``libraries/AP_Motors/AP_MotorsMulticopter.cpp``
= MM, ``AP_MotorsMatrix.cpp`` = MX, ``AP_Motors_Thrust_Linearization.cpp`` = TL,
``AC_PosControl`` = PC) and PX4-Autopilot ``44013e351c``
(``MulticopterThrowLaunch.cpp`` = TLP, ``PositionControl.cpp`` = PXC,
``FlightTaskManualAltitude.cpp`` = MA, ``mode_requirements.cpp`` = MR); the numbers
the tests expect are read off those lines, not off this code.  The estimator is
checked against the closed form of a double integrator.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from controller import ardrone2
from plant.builtin import paper_test_1
from plant.scenario import Scenario
from sim import outcome as O
from sim import simulate, simulate_batch
from sim.contenders import ArduPilotThrow, Px4Throw, applicable
from sim.contenders import layout as C
from sim.contenders.ardupilot import (
    height_done,
    idle_thrust,
    spool_step,
    throw_detected,
    uprighting_done,
)
from sim.contenders.control import heading, mix_attitude_first, tilt_error
from sim.contenders.estimator import nav_fix, nav_predict, nav_state
from sim.contenders.px4 import px4_launch_state, px4_thrust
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


def test_ardupilot_detection_is_the_sources_or_and_the_wikis_and_an_option() -> None:
    """MT 295: ``(free_falling || high_speed) && changing_height && no_throw_action``."""
    src = ArduPilotThrow().pack()  # the default is the source's reading
    assert _detect_sequence(src, (3.0, 0.0, 3.9)) is not None  # 4.92 m/s, in free fall
    assert _detect_sequence(src, (6.0, 0.0, 0.3)) is None  # climbing below 0.5 m/s (MT 273)
    # a 0.6 m/s toss in free fall: the candidate at 0.6 m/s is confirmed 0.255 s later
    assert _detect_sequence(src, (0.0, 0.0, 0.6)) is not None
    assert _detect_sequence(src, (0.0, 0.0, 0.4)) is None  # never climbing 0.5 m/s
    # the wiki's AND (speed and free fall), an option
    doc = ArduPilotThrow(speed_gate="documented").pack()
    assert _detect_sequence(doc, (3.0, 0.0, 3.9)) is None  # 4.92 m/s: below the 5 m/s (MT 266)
    assert _detect_sequence(doc, (3.0, 0.0, 4.1)) is not None  # 5.08 m/s
    # fast but not in free fall (0.4 g of world-vertical specific force, MT 277): the OR
    # still detects it on speed, the AND does not
    half = (0.0, 0.0, 0.4 * G)
    for cp, seen in ((src, True), (doc, False)):
        cs = _state()
        vs = [(4.0, 0.0, 4.0 - 0.6 * G * k * 0.005) for k in range(200)]
        hits = [throw_detected(cp, cs, k * 0.005, half, ZERO, LEVEL, G, v, True)
                for k, v in enumerate(vs)]  # fmt: skip
        assert any(hits) == seen


def test_ardupilot_needs_a_position_and_a_release() -> None:
    """MT 258-260 (HORIZ_POS_ABS) and MT 280 (body specific force below 1 g)."""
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
    assert height_done(classic, cs, 0.1, 6.0, 0.0)  # above it: the error is signed (MT 321)
    assert not height_done(newer, cs, 0.1, 4.6, -3.0)  # and slower than 0.5 m/s ...
    assert height_done(newer, cs, 2.1, 4.6, -3.0)  # ... or 2 s in the stage


def _spool_ticks(cp: np.ndarray, dt: float, waiting: float) -> int:
    """Ticks from the throw's detection to THROTTLE_UNLIMITED, after ``waiting`` s armed."""
    cs = _state()
    wait = C.SPOOL_GROUND_IDLE if cp[C.CP_MOT_START] != 0.0 else C.SPOOL_SHUT_DOWN
    for _ in range(round(waiting / dt)):
        spool_step(cp, cs, dt, wait)
    n = 0
    while spool_step(cp, cs, dt, C.SPOOL_THROTTLE_UNLIMITED) != C.SPOOL_THROTTLE_UNLIMITED:
        n += 1
        assert n < 10_000
    return n + 1


@pytest.mark.parametrize("dt", [0.0025, 0.005])
def test_ardupilot_spool_up_as_output_logic(dt: float) -> None:
    """Throw_Wait_Throttle_Unlimited ends at THROTTLE_UNLIMITED (MT 61-62).  Read off
    output_logic: SHUT_DOWN -> GROUND_IDLE takes a tick (MM 547-549); the ratio rises by
    dt / MOT_SPOOL_TIME to 1 (MM 582-593); SPOOLING_UP passes at once with the throttle at
    0 (MM 630-635): 0.5 s and 2 ticks from stop; from MOT_SPIN_ARM (ratio 0.1 / 0.15,
    MM 595-604) (1 - 2/3) 0.5 = 0.167 s and 1 tick.  Not the two full ramps (1.0 s,
    0.67 s) of the user documentation's reading."""
    # (one tick either way: the ratio's float sum may fall a hair short of 1, as in the firmware)
    stop = _spool_ticks(ArduPilotThrow().pack(), dt, 1.0)
    assert abs(stop - (round(0.5 / dt) + 2)) <= 1
    assert abs(stop * dt - 0.5) <= 2 * dt + 1e-12
    arm = _spool_ticks(ArduPilotThrow(THROW_MOT_START=1).pack(), dt, 1.0)
    assert abs(arm * dt - 0.5 / 3) <= 2 * dt + 1e-12
    # the ground-idle ratio after arming, spinning: MOT_SPIN_ARM / MOT_SPIN_MIN (MM 601-603)
    cs = _state()
    cp = ArduPilotThrow(THROW_MOT_START=1).pack()
    for _ in range(400):
        spool_step(cp, cs, dt, C.SPOOL_GROUND_IDLE)
    assert cs[C.CS_SPOOL] == C.SPOOL_GROUND_IDLE
    assert cs[C.CS_SPIN_UP] == pytest.approx(0.10 / 0.15)
    # MOT_SPOOL_TIME below 0.05 s is raised to 0.05 s (MM 533-536)
    fast = _spool_ticks(ArduPilotThrow(MOT_SPOOL_TIME=0.0).pack(), dt, 1.0)
    assert abs(fast - (round(0.05 / dt) + 2)) <= 1


def test_ardupilot_idle_thrust_is_near_zero() -> None:
    """The thrust curve starts at MOT_SPIN_MIN (TL 104-108: zero thrust demand is the
    actuator output MOT_SPIN_MIN): at and below it the rotors give almost nothing."""
    cp = ArduPilotThrow().pack()
    assert idle_thrust(cp, 0.0) == 0.0
    assert idle_thrust(cp, 0.15) == pytest.approx(0.01)
    assert idle_thrust(cp, 0.10) == pytest.approx(0.01 * (0.10 / 0.15) ** 2)
    assert idle_thrust(cp, 0.10) < 0.005  # not the old linear 10 % of full thrust
    assert idle_thrust(cp, 0.5) == pytest.approx(0.01)  # only defined up to MOT_SPIN_MIN


def test_not_applicable_without_a_position() -> None:
    """ModeThrow::requires_GPS() is true (mode.h 1793): Copter::set_mode refuses Throw mode
    without a position (mode.cpp 304-309).  PX4 arms in Altitude mode, which needs only an
    altitude (MR 65-69), so it flies every throw."""
    assert not applicable(ArduPilotThrow().pack(gps_on=False))
    assert not applicable(ArduPilotThrow(THROW_MOT_START=1).pack(gps_on=False))
    assert applicable(ArduPilotThrow().pack(gps_on=True))
    assert applicable(ArduPilotThrow(setting="2026", THROW_TYPE=1).pack(gps_on=False))
    assert applicable(Px4Throw().pack(gps_on=False))
    cats = O.classify([False, True], [False, False], [False, False], [False, True],
                      [False, True])  # fmt: skip
    assert list(cats) == [O.NOT_APPLICABLE, O.RECOVERED]


def test_px4_vertical_control_is_thrust_limited() -> None:
    """PXC 140-222: the velocity loop's acceleration is not clamped (MPC_ACC_UP_MAX = 4 m/s^2
    shapes only the sticks' trajectory); the collective lies in [MPC_THR_MIN, MPC_THR_MAX]
    of full thrust, vertical first with MPC_THR_XY_MARG kept for the horizontal."""
    from controller import layout as L
    from controller.params import ControllerParams

    p = ControllerParams().pack()
    m, g, fmax = p[L.P_MASS], p[L.P_G], p[L.P_FMAX]
    cp = Px4Throw().pack()
    t_d, f = px4_thrust(p, cp, 0.0, 0.0, 8.0)  # 8 m/s^2 up: more than MPC_ACC_UP_MAX
    assert t_d == pytest.approx((0.0, 0.0, 1.0))
    assert f == pytest.approx(min(m * (g + 8.0), fmax))
    _, f = px4_thrust(p, cp, 0.0, 0.0, 50.0)
    assert f == pytest.approx(fmax)  # MPC_THR_MAX = 1
    _, f = px4_thrust(p, cp, 0.0, 0.0, -g)
    assert f == pytest.approx(0.12 * fmax)  # MPC_THR_MIN (PXC 220)
    # saturated with a horizontal demand: vertical gets sqrt(1 - 0.3^2) of the maximum
    t_d, f = px4_thrust(p, cp, 5.0, 0.0, 50.0)
    assert f == pytest.approx(fmax)
    assert f * t_d[2] == pytest.approx(fmax * math.sqrt(1.0 - 0.3**2))
    assert f * t_d[0] == pytest.approx(0.3 * fmax)


def test_px4_states() -> None:
    cp = Px4Throw().pack()
    cs = _state()
    assert px4_launch_state(cp, cs, 0.0, (3.0, 0.0, 3.9)) == C.ST_WAITING  # 4.92 m/s
    assert px4_launch_state(cp, cs, 0.1, (3.0, 0.0, 4.1)) == C.ST_SPOOL  # 5.08 m/s: detected
    assert px4_launch_state(cp, cs, 0.2, (3.0, 0.0, 0.01)) == C.ST_SPOOL  # still climbing
    assert px4_launch_state(cp, cs, 0.3, (3.0, 0.0, -0.01)) == C.ST_UPRIGHT  # falling: motors
    # TLP 67: COM_THROW_SPEED is the threshold, strictly longer than it
    slow = Px4Throw(COM_THROW_SPEED=3.0).pack()
    cs = _state()
    assert px4_launch_state(slow, cs, 0.0, (0.0, 0.0, 2.99)) == C.ST_WAITING
    assert px4_launch_state(slow, cs, 0.1, (0.0, 0.0, 3.01)) == C.ST_SPOOL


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


GENTLE = [ArduPilotThrow(), ArduPilotThrow(THROW_MOT_START=1), ArduPilotThrow(setting="2026"),
          Px4Throw()]  # fmt: skip


GENTLE_IDS = ["ardupilot", "ardupilot-spinning", "ardupilot-2026", "px4"]


@pytest.mark.parametrize("contender", GENTLE, ids=GENTLE_IDS)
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
    if isinstance(contender, ArduPilotThrow):
        # in the closed loop too, the spool stage lasts MOT_SPOOL_TIME from stop, a third of it
        # from MOT_SPIN_ARM (MM 582-604), and a few ticks
        t = {s: t for t, s, _ in reversed(r.stage_changes())}
        want = 0.5 if contender.THROW_MOT_START == 0 else 0.5 / 3
        assert abs(t[C.ST_UPRIGHT] - t[C.ST_SPOOL] - want) <= 0.0151


FIRMWARES = [ArduPilotThrow(), ArduPilotThrow(THROW_MOT_START=1), Px4Throw()]


@pytest.mark.parametrize("contender", FIRMWARES, ids=["ardupilot-0", "ardupilot-1", "px4"])
def test_documented_throws_with_a_modern_esc_are_recovered(
    contender: ArduPilotThrow | Px4Throw,
) -> None:
    """Throws as the firmwares document them (upright, 5-8 m/s up, about 2 m high, GPS)
    with a 0.15 s ESC: each firmware recovers them, as it does in the field (PX4's guide:
    "throwing it to around 2 m altitude and 2 m away should suffice")."""
    quick = dataclasses.replace(ardrone2(), esc_startup=0.15)
    for v, h in ((5.5, 1.6), (6.5, 1.9), (7.5, 2.2)):
        r = simulate(_throw(v, height=h), contender=contender, gps=True, plant_airframe=quick)
        assert r.outcome.category == "recovered and flew on", (v, h, r.outcome.summary())


def test_ardupilot_slow_throw_detected_by_the_source_not_by_the_wiki() -> None:
    """A 4 m/s throw from 1.5 m: the source's OR (MT 295) sees the free fall and starts the
    motors; the wiki's AND (5 m/s *and* free fall) leaves them off and it falls."""
    r = simulate(_throw(4.0, height=1.5), contender=ArduPilotThrow(), gps=True)
    assert r.outcome.t_launch is not None
    doc = ArduPilotThrow(speed_gate="documented")
    r = simulate(_throw(4.0, height=1.5), contender=doc, gps=True)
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


def test_ardupilot_without_gps_never_starts_and_is_not_applicable() -> None:
    r = simulate(_throw(7.5, height=3.0), contender=ArduPilotThrow(), gps=False)
    assert r.outcome.t_launch is None  # no position: no throw detected (MT 258-260)
    assert r.outcome.category == "not applicable"  # and the mode cannot be armed (mode.h 1793)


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
    from plant.dynamics import MODE_FLIGHT, rk4_step
    from plant.params import pack_airframe
    from sim.contenders.control import motor_commands, rate_torque

    params = ControllerParams()
    p, pp, cp = params.pack(), pack_airframe(params.airframe), ArduPilotThrow().pack()
    cs = _state()
    x = np.zeros(X.N_X)
    x[X.X_Q] = 1.0
    hover = p[L.P_MASS] * p[L.P_G]
    x[X.X_M : X.X_M + 4] = math.sqrt(hover / 4 / p[L.P_KF])
    wx, cmd = [], (0.0, 0.0, 0.0, 0.0)
    for k in range(600):  # 0.6 s at 1 kHz, the controller every 5 steps
        if k % 5 == 0:
            w = (x[X.X_W], x[X.X_W + 1], x[X.X_W + 2])
            tau = rate_torque(p, cp, cs, (1.0, 0.0, 0.0), w, 0.005 if k else 0.0)
            cmd = motor_commands(p, tau, hover)[1]
            wx.append(w[0])
        rk4_step(pp, x, cmd, 0.001, MODE_FLIGHT)
    wx_a = np.asarray(wx)
    assert wx_a.max() < 1.15
    settled = np.flatnonzero(np.abs(wx_a - 1.0) > 0.05)
    assert settled[-1] * 0.005 < 0.3
