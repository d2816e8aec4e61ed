"""Throw scenarios: frozen dataclasses, TOML, the built-in throws, and packing for the kernel.

A scenario file gives any subset of the fields; what it omits keeps the
default (the defaults are ``paper-test-1``)::

    name = "my-throw"
    duration = 20.0
    [hand]
    t_grab = 4.0              # on the ground until here [s]
    release_height = 1.9      # [m]
    push_acc = 28.0           # peak hand acceleration [m/s^2]
    push_direction = [0.3, 0.0, 1.0]
    spin = [0.0, 0.0, 7.0]    # body rate at release [rad/s]
    spin_time = 1.6           # the spin-up starts 1.6 s before the release
    [airframe]                # the hardware this throw is flown with (omitted or nan:
    esc_startup = 0.15        # the airframe's): the ESCs' start-up [s]
    tau_motor = 0.03          # and the rotors' time constant [s]
    [pilot]
    z_usr = 0.5
    t_land = 14.8
    [[pilot.joystick]]        # keyframes, linearly interpolated
    t = 12.0
    yaw = 0.5

Unknown keys, wrong types, negative durations and non-unit quaternions are
:class:`~controller.errors.ParameterError` naming the field.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from controller.config import from_mapping, read_toml, to_mapping, write_toml
from controller.errors import ParameterError
from controller.params import Airframe
from controller.quaternion import from_axis_angle
from plant import layout as X
from plant.hand import profile

FloatArray = npt.NDArray[np.float64]
Vec3T = tuple[float, float, float]
QuatT = tuple[float, float, float, float]
UNIT_TOLERANCE = 1e-6


def _unit(key: str, q: QuatT) -> None:
    n = math.sqrt(sum(c * c for c in q))
    if abs(n - 1.0) > UNIT_TOLERANCE:
        raise ParameterError(
            key, f"not a unit quaternion (norm {n:.6g}); give (w, x, y, z) of norm 1"
        )


def _positive(obj: Any, prefix: str, names: tuple[str, ...], strict: bool = True) -> None:
    for name in names:
        v = getattr(obj, name)
        if v < 0.0 or (strict and v == 0.0):
            raise ParameterError(
                f"{prefix}.{name}", f"must be {'>' if strict else '>='} 0, got {v!r}"
            )


def tilted(angle_deg: float) -> QuatT:
    """An attitude tilted ``angle_deg`` about the body's (1, 1, 0) diagonal, (w, x, y, z)."""
    half = math.radians(angle_deg) / 2.0
    s = math.sin(half) / math.sqrt(2.0)
    return (math.cos(half), s, s, 0.0)


@dataclass(frozen=True, slots=True)
class Hand:
    """The thrower: time on the ground, the grab, the push, the spin-up, the release.

    Attributes
    ----------
    t_grab : time on the ground before the hand takes it [s].
    t_lift : duration of the lift to the hold point [s].
    ground_yaw : heading on the ground [rad].
    hold_attitude : attitude in the hand before the push (w, x, y, z), unit.
    t_push : start of the push [s] (after the lift).
    push_duration : [s]; release at ``t_push + push_duration``.
    push_acc : peak hand acceleration [m/s^2].
    push_direction : direction of the push, world ENU (normalised here).
    push_profile : ``sin2``, ``ramp`` or ``constant`` (see :mod:`plant.hand`).
    spin : body rate reached at release [rad/s], body FLU.
    spin_time : the spin-up lasts this long, ending at the release [s]; up to
        ``push_duration`` it is the push's own, longer starts it in the hand
        before the push (but never before the lift ends: a shortened timeline
        shortens the spin-up, see :attr:`spin_up`).
    release_height : height at release [m] (the hold point is placed so).
    jolt_time, jolt_duration, jolt_acc : a knock while the vehicle is held (start
        [s], duration [s], peak horizontal acceleration [m/s^2]; 0: none), e.g. a
        handling spike that latches gamma_mu before the real throw.
    """

    t_grab: float = 4.0
    t_lift: float = 1.5
    ground_yaw: float = 0.0
    hold_attitude: QuatT = field(default_factory=lambda: tilted(15.0))
    t_push: float = 6.9
    push_duration: float = 0.4
    push_acc: float = 28.0
    push_direction: Vec3T = (0.3, 0.0, 1.0)
    push_profile: str = "sin2"
    spin: Vec3T = (0.0, 0.0, 7.0)
    spin_time: float = 1.6
    release_height: float = 1.9
    jolt_time: float = 0.0
    jolt_duration: float = 0.1
    jolt_acc: float = 0.0

    def __post_init__(self) -> None:
        _positive(self, "hand", ("t_lift", "push_duration", "release_height", "jolt_duration"))
        _positive(self, "hand", ("t_grab", "push_acc", "spin_time", "jolt_acc"), strict=False)
        _unit("hand.hold_attitude", self.hold_attitude)
        if self.t_push < self.t_grab + self.t_lift:
            raise ParameterError(
                "hand.t_push", f"the push ({self.t_push} s) starts before the lift ends "
                f"(t_grab + t_lift = {self.t_grab + self.t_lift} s)"
            )  # fmt: skip
        held = self.t_grab + self.t_lift
        if self.jolt_acc > 0.0 and not (
            held <= self.jolt_time and self.jolt_time + self.jolt_duration <= self.t_push
        ):
            raise ParameterError(
                "hand.jolt_time", f"the knock must fall while the vehicle is held still "
                f"({held} to {self.t_push} s)"
            )  # fmt: skip
        if math.hypot(*self.push_direction) == 0.0:
            raise ParameterError("hand.push_direction", "must not be the zero vector")
        if self.push_profile not in X.PROFILES:
            raise ParameterError(
                "hand.push_profile", f"one of {sorted(X.PROFILES)}, got {self.push_profile!r}"
            )
        if self.hold_point()[2] <= 0.0:
            raise ParameterError(
                "hand.release_height", "the push would have to start below the ground; raise it"
            )

    @property
    def t_release(self) -> float:
        """Release time [s]."""
        return self.t_push + self.push_duration

    @property
    def spin_up(self) -> float:
        """How long the spin-up lasts [s]: ``spin_time``, cut to start once the lift has ended."""
        return min(self.spin_time, self.t_release - (self.t_grab + self.t_lift))

    @property
    def direction(self) -> Vec3T:
        """Unit push direction (world)."""
        n = math.hypot(*self.push_direction)
        d = self.push_direction
        return (d[0] / n, d[1] / n, d[2] / n)

    def displacement(self) -> Vec3T:
        """How far the push carries the hand [m]: ``push_acc T^2 S2(1)`` along the direction."""
        s2 = profile(X.PROFILES[self.push_profile], 1.0)[2]
        k = self.push_acc * self.push_duration**2 * s2
        d = self.direction
        return (k * d[0], k * d[1], k * d[2])

    def hold_point(self) -> Vec3T:
        """Where the push starts, so that the release is at ``(0, 0, release_height)`` [m]."""
        dx, dy, dz = self.displacement()
        return (-dx, -dy, self.release_height - dz)


@dataclass(frozen=True, slots=True)
class JoystickKey:
    """A joystick keyframe: at ``t`` [s] the pilot asks for roll, pitch, yaw [rad] on ``q_usr``."""

    t: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class Pilot:
    """References after the handover: ``q_usr``, ``z_usr``, a joystick profile, the landing.

    Attributes
    ----------
    z_usr : altitude reference [m] (the paper: 0.5).
    q_usr : attitude reference (w, x, y, z), unit.
    t_land : the pilot starts landing: ``z_usr`` descends to 0 [s].
    v_land : at this speed [m/s].
    joystick : keyframes composed onto ``q_usr`` (at most ``MAX_KEYS``).
    """

    z_usr: float = 0.5
    q_usr: QuatT = (1.0, 0.0, 0.0, 0.0)
    t_land: float = 14.8
    v_land: float = 0.3
    joystick: tuple[JoystickKey, ...] = ()

    def __post_init__(self) -> None:
        _positive(self, "pilot", ("v_land",))
        _positive(self, "pilot", ("z_usr", "t_land"), strict=False)
        _unit("pilot.q_usr", self.q_usr)
        if len(self.joystick) > X.MAX_KEYS:
            raise ParameterError("pilot.joystick", f"at most {X.MAX_KEYS} keyframes")
        ts = [k.t for k in self.joystick]
        if any(b <= a for a, b in itertools.pairwise(ts)):
            raise ParameterError("pilot.joystick", "keyframe times must increase")


@dataclass(frozen=True, slots=True)
class Sensors:
    """Noise of the sensor models (one standard deviation per sample) and the filter's tuning.

    Attributes
    ----------
    acc_noise : accelerometer white noise [m/s^2].
    gyro_noise : gyro white noise [rad/s].
    gyro_bias : standard deviation of each vehicle's constant gyro bias [rad/s].
    attitude_noise : white rotation noise on the attitude estimate [rad] (0: the truth).
    altimeter_noise : sonar range noise [m].
    kf_acc_sigma : the Kalman filter's process noise, white acceleration [m/s^2].
    """

    acc_noise: float = 0.05
    gyro_noise: float = 0.005
    gyro_bias: float = 0.005
    attitude_noise: float = 0.0
    altimeter_noise: float = 0.01
    kf_acc_sigma: float = 0.5

    def __post_init__(self) -> None:
        names = ("acc_noise", "gyro_noise", "gyro_bias", "attitude_noise", "altimeter_noise")
        _positive(self, "sensors", names, strict=False)
        _positive(self, "sensors", ("kf_acc_sigma",))


@dataclass(frozen=True, slots=True)
class Ground:
    """What the ground does: a touchdown faster or more tilted than this is a crash."""

    crash_speed: float = 2.0
    crash_tilt: float = math.radians(60.0)

    def __post_init__(self) -> None:
        _positive(self, "ground", ("crash_speed", "crash_tilt"))


@dataclass(frozen=True, slots=True)
class Hardware:
    """The motors and ESCs this throw is flown with, over the airframe's (NaN: the airframe's).

    The model (:func:`plant.dynamics.gate_motors`, :mod:`plant.dynamics`): once the motors
    are enabled the ESCs give no thrust for ``esc_startup`` seconds, then each rotor follows
    its command with the first-order lag ``tau_motor``; motors already running (enabled in
    the hand, e.g. a throw mode's spin-when-armed) pay no start-up, and at idle give little
    thrust (``k_f w^2`` of a slow rotor).
    """

    esc_startup: float = math.nan
    tau_motor: float = math.nan

    def __post_init__(self) -> None:
        if self.esc_startup < 0.0:
            raise ParameterError("airframe.esc_startup", f"must be >= 0, got {self.esc_startup!r}")
        if self.tau_motor <= 0.0:
            raise ParameterError("airframe.tau_motor", f"must be > 0, got {self.tau_motor!r}")

    def apply(self, airframe: Airframe) -> Airframe:
        """``airframe`` with the values given here."""
        changes = {
            k: getattr(self, k)
            for k in ("esc_startup", "tau_motor")
            if not math.isnan(getattr(self, k))
        }
        return dataclasses.replace(airframe, **changes) if changes else airframe


@dataclass(frozen=True, slots=True)
class SimSettings:
    """Step sizes: fixed-step RK4 at ``physics_rate``, the controller at ``controller_rate``.

    ``settle_window`` [s]: the settled attitude error is averaged over this long
    before the landing starts.
    """

    physics_rate: float = 1000.0
    controller_rate: float = 200.0
    settle_window: float = 1.0

    def __post_init__(self) -> None:
        _positive(self, "sim", ("physics_rate", "controller_rate", "settle_window"))


@dataclass(frozen=True, slots=True)
class Scenario:
    """One throw: the hand, the pilot, the sensors, the ground, the step sizes and the hardware
    (``airframe``: the ESC start-up and rotor lag over the airframe's)."""

    name: str = "paper-test-1"
    description: str = ""
    duration: float = 20.0
    hand: Hand = field(default_factory=Hand)
    pilot: Pilot = field(default_factory=Pilot)
    sensors: Sensors = field(default_factory=Sensors)
    ground: Ground = field(default_factory=Ground)
    sim: SimSettings = field(default_factory=SimSettings)
    airframe: Hardware = field(default_factory=Hardware)

    def __post_init__(self) -> None:
        if self.duration <= 0.0:
            raise ParameterError("duration", f"must be > 0, got {self.duration!r}")
        if self.hand.t_release >= self.duration:
            raise ParameterError("duration", f"ends before the release at {self.hand.t_release} s")

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return dataclasses.replace(self, **changes)

    # ---- TOML --------------------------------------------------------------
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> Scenario:
        """Build from a TOML-shaped mapping; unknown keys are errors naming the key."""
        data = dict(data)
        pilot = dict(data.pop("pilot", {}))
        keys = pilot.pop("joystick", [])
        if not isinstance(keys, list) or not all(isinstance(k, Mapping) for k in keys):
            raise ParameterError("pilot.joystick", "expected an array of tables [[pilot.joystick]]")
        joystick = tuple(
            from_mapping(JoystickKey, k, prefix=f"pilot.joystick[{i}]") for i, k in enumerate(keys)
        )
        base = from_mapping(cls, data)
        p = from_mapping(Pilot, pilot, prefix="pilot")
        return base.replace(pilot=dataclasses.replace(p, joystick=joystick))

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        """Load a scenario file (see the module docstring)."""
        data = read_toml(path)
        if not data:
            raise ParameterError(
                str(path),
                "an empty scenario file: give at least one field (see 'flightlog simulate "
                "--help'), or name a built-in such as paper-test-1 to fly the defaults",
            )
        data.setdefault("name", Path(path).stem)
        try:
            return cls.from_mapping(data)
        except ParameterError as err:
            raise ParameterError(f"{path}: {err.key}", err.reason) from None

    def to_mapping(self) -> dict[str, Any]:
        """Every value, TOML-ready (``from_mapping`` reads it back)."""
        out = to_mapping(self)
        out["pilot"]["joystick"] = [to_mapping(k) for k in self.pilot.joystick]
        given = {k: v for k, v in out.pop("airframe").items() if not math.isnan(v)}
        if given:  # NaN: the airframe's (TOML files omit the key)
            out["airframe"] = given
        return out

    def to_toml(self, path: str | Path) -> None:
        """Save every value."""
        write_toml(path, self.to_mapping())

    # ---- kernel ------------------------------------------------------------
    def steps(self, airframe: Airframe) -> tuple[int, int, int]:
        """Physics steps per controller tick, IMU sample and altimeter sample."""
        rate = self.sim.physics_rate
        out = []
        for key, r in (
            ("sim.controller_rate", self.sim.controller_rate),
            ("airframe.imu_rate", airframe.imu_rate),
            ("airframe.altimeter_rate", airframe.altimeter_rate),
        ):
            n = rate / r
            if r > rate or abs(n - round(n)) > 1e-9:
                raise ParameterError(key, f"{r:g} Hz must divide the physics rate {rate:g} Hz")
            out.append(round(n))
        return out[0], out[1], out[2]

    def pack(self, airframe: Airframe) -> FloatArray:
        """The scenario vector ``(N_SC,)`` of the compiled runner (:mod:`plant.layout`)."""
        h, pi, se = self.hand, self.pilot, self.sensors
        sc = np.zeros(X.N_SC)
        sc[X.SC_DURATION] = self.duration
        sc[X.SC_DT] = 1.0 / self.sim.physics_rate
        sc[X.SC_N_CTRL], sc[X.SC_N_IMU], sc[X.SC_N_ALT] = self.steps(airframe)
        sc[X.SC_GROUND_Q : X.SC_GROUND_Q + 4] = from_axis_angle((0.0, 0.0, h.ground_yaw))
        sc[X.SC_T_GRAB], sc[X.SC_T_LIFT] = h.t_grab, h.t_lift
        sc[X.SC_HOLD_P : X.SC_HOLD_P + 3] = h.hold_point()
        sc[X.SC_HOLD_Q : X.SC_HOLD_Q + 4] = np.asarray(h.hold_attitude) / np.linalg.norm(
            h.hold_attitude
        )
        sc[X.SC_T_PUSH], sc[X.SC_PUSH_DUR], sc[X.SC_PUSH_ACC] = (
            h.t_push,
            h.push_duration,
            h.push_acc,
        )
        sc[X.SC_PUSH_DIR : X.SC_PUSH_DIR + 3] = h.direction
        sc[X.SC_PUSH_PROFILE] = X.PROFILES[h.push_profile]
        sc[X.SC_SPIN : X.SC_SPIN + 3] = h.spin
        sc[X.SC_Z_USR] = pi.z_usr
        sc[X.SC_Q_USR : X.SC_Q_USR + 4] = np.asarray(pi.q_usr) / np.linalg.norm(pi.q_usr)
        sc[X.SC_T_LAND], sc[X.SC_V_LAND] = pi.t_land, pi.v_land
        sc[X.SC_N_KEYS] = len(pi.joystick)
        for i, k in enumerate(pi.joystick):
            sc[X.SC_KEYS + 4 * i : X.SC_KEYS + 4 * i + 4] = (k.t, k.roll, k.pitch, k.yaw)
        sc[X.SC_ACC_NOISE], sc[X.SC_GYRO_NOISE] = se.acc_noise, se.gyro_noise
        sc[X.SC_GYRO_BIAS], sc[X.SC_ATT_NOISE] = se.gyro_bias, se.attitude_noise
        sc[X.SC_ALT_NOISE], sc[X.SC_KF_ACC_SIGMA] = se.altimeter_noise, se.kf_acc_sigma
        sc[X.SC_CRASH_SPEED] = self.ground.crash_speed
        sc[X.SC_COS_CRASH_TILT] = math.cos(self.ground.crash_tilt)
        sc[X.SC_SETTLE] = self.sim.settle_window
        sc[X.SC_T_RELEASE] = h.t_release
        sc[X.SC_SPIN_TIME] = h.spin_up
        sc[X.SC_JOLT_T], sc[X.SC_JOLT_DUR], sc[X.SC_JOLT_ACC] = (
            h.jolt_time,
            h.jolt_duration,
            h.jolt_acc,
        )
        return sc
