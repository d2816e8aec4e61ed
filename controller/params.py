"""Controller parameters: Table I gains, thrust/altitude settings, airframe, actuator scaling.

All are frozen dataclasses, loadable from and savable to TOML
(:meth:`ControllerParams.from_toml`, :meth:`ControllerParams.to_toml`).  A TOML
file may give any subset; what it omits keeps the default::

    variant = "paper-errata-gated"  # the default; or "paper-errata", "gated-handover", "paper"
    scaling = "fl-air"         # or "si", or a table {name, torque = [..], thrust}
    airframe = "ardrone2"      # or a table with the Airframe fields
    [gains]
    K_p = [3.5, 3.5, 2.0]
    [recovery]
    z_min = 1.0
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.config import from_mapping, read_toml, to_mapping, write_toml
from controller.errors import FlightlogWarning, ParameterError

G = 9.81
"""Gravitational acceleration [m/s^2] used throughout (the paper's g)."""

Vec3T = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Gains:
    """Switching thresholds and control gains of the paper, Table I by default.

    Attributes
    ----------
    alpha_a, beta_a : free-fall switch (35): threshold [m/s^2] (g/2), slope [s^2/m].
    alpha_theta, beta_theta : attitude-recovered switch (38): threshold [rad], slope [1/rad].
    alpha_Omega, beta_Omega : rate-recovered switch (39): threshold [rad/s], slope [s/rad].
    alpha_mu, beta_mu, zeta_mu : motor activation (46): launch threshold [m/s^2] (2 g),
        slope [s^2/m], integral gain [1/s].
    beta_R : handover (40) integral gain [1/s].
    k_pz, k_dz : altitude PD of (8), law thrust units per m and per m/s.
    K_p : attitude gain of (37), diagonal, law torque units per rad (inside Gamma).
    K_d1 : rate damping of (37) outside Gamma, law torque units per rad/s.
    K_d2 : rate gain of (37) inside Gamma, per rad/s (Table I: 0.5 K_d1).
    """

    alpha_a: float = G / 2
    beta_a: float = 10.0
    alpha_theta: float = math.pi / 4
    beta_theta: float = 10.0
    alpha_Omega: float = math.pi / 4
    beta_Omega: float = 10.0
    alpha_mu: float = 2 * G
    beta_mu: float = 10.0
    zeta_mu: float = 10.0
    beta_R: float = 10.0
    k_pz: float = 0.6
    k_dz: float = 0.25
    K_p: Vec3T = (3.5, 3.5, 2.0)
    K_d1: Vec3T = (0.065, 0.065, 0.065)
    K_d2: Vec3T = (0.0325, 0.0325, 0.0325)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            values = value if isinstance(value, tuple) else (value,)
            if any(v < 0 for v in values):
                raise ParameterError(f"gains.{f.name}", f"must be >= 0, got {value!r}")


@dataclass(frozen=True, slots=True)
class Recovery:
    """Thrust limits of (8), the altitude recovery ramp (49)-(51) and the landing reset.

    Attributes
    ----------
    F_min_weight : F_min of (8) as a fraction of the weight m g [-].  While the
        vehicle is tilted past ``cos_min`` (e.g. inverted) the thrust is F_min, so
        the specific force is at most about ``F_min / m``; the free-fall switch
        gamma_a (35) only rises above ``alpha_a``.  With ``F_min < m alpha_a`` an
        inverted vehicle keeps gamma_a ~ 0, the attitude term of (37) stays off
        and it is never righted: :class:`ControllerParams` warns about it.
    F_max_fraction : F_max as a fraction of the airframe's total ``4 f_max`` [-].
    cos_min : below this cos(theta_xy) the thrust is F_min (8) (paper: 0) [-].
    z_min : minimum safety altitude of (50) [m].
    v_zr : descent speed of the recovery ramp (51) [m/s].
    z_land : the vehicle counts as landed below this measured height, while the
        pilot's ``z_usr`` is also below it [m].
    t_land : landed this long (motors commanded off on the ground) resets every
        integral and latch for a new deployment (section VI) [s].
    v_land : and with |z_dot| below this [m/s].
    """

    F_min_weight: float = 0.6
    F_max_fraction: float = 1.0
    cos_min: float = 0.0
    z_min: float = 1.0
    v_zr: float = 0.3
    z_land: float = 0.1
    t_land: float = 0.5
    v_land: float = 0.3

    def __post_init__(self) -> None:
        if not 0.0 < self.F_max_fraction <= 1.0:
            raise ParameterError("recovery.F_max_fraction", "must be in (0, 1]")
        if self.F_min_weight < 0.0:
            raise ParameterError("recovery.F_min_weight", "must be >= 0")
        if not -1.0 <= self.cos_min < 1.0:
            raise ParameterError("recovery.cos_min", "must be in [-1, 1)")
        for name in ("v_zr", "t_land", "v_land"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"recovery.{name}", "must be > 0")


@dataclass(frozen=True, slots=True)
class Airframe:
    """Rigid body, rotors and sensors of a quadrotor (SI units, body FLU).

    The default is the Parrot AR.Drone 2.0 (:func:`ardrone2`); see its docstring
    for sources.  Motor order and geometry follow the paper's mixer (42): motor 1
    rear-left, 2 front-right, 3 rear-right, 4 front-left.

    Attributes
    ----------
    name : preset name.
    mass : [kg].  inertia : principal moments (Jxx, Jyy, Jzz) [kg m^2].
    motor_xy : rotor positions (x, y) in the body frame [m].
    motor_spin : spin of each rotor about body +z (+1 counter-clockwise seen from
        above); its drag torque on the body is ``-spin * c_tau * f``.
    k_f : thrust coefficient, ``f = k_f w^2`` [N/(rad/s)^2].
    c_tau : yaw reaction torque per newton of thrust [m] (drag coeff. / k_f).
    f_max : maximum thrust of one rotor [N].
    tau_motor : first-order rotor speed time constant [s].
    esc_startup : time sensorless ESCs give no thrust after the motors are enabled [s].
    drag : linear drag coefficients per body axis [N/(m/s)].
    imu_rate : IMU sample rate [Hz].  gyro_range : [rad/s].  acc_range : [m/s^2].
    altimeter_rate : [Hz].  altimeter_range : (min, max) [m].
    altimeter_cone : tilt beyond which the ultrasonic echo is lost [rad].
    """

    name: str = "ardrone2"
    mass: float = 0.429
    inertia: Vec3T = (2.2376e-3, 2.9852e-3, 4.8037e-3)
    motor_xy: tuple[tuple[float, float], ...] = (
        (-0.1785, 0.1785),
        (0.1785, -0.1785),
        (-0.1785, -0.1785),
        (0.1785, 0.1785),
    )
    motor_spin: tuple[float, float, float, float] = (-1.0, -1.0, 1.0, 1.0)
    k_f: float = 8.048e-6
    c_tau: float = 2.423e-7 / 8.048e-6
    f_max: float = 2.0
    tau_motor: float = 0.015
    esc_startup: float = 1.0
    drag: Vec3T = (0.1, 0.1, 0.15)
    imu_rate: float = 200.0
    gyro_range: float = math.radians(2000.0)
    acc_range: float = 4 * G
    altimeter_rate: float = 25.0
    altimeter_range: tuple[float, float] = (0.2, 6.0)
    altimeter_cone: float = math.radians(30.0)

    def __post_init__(self) -> None:
        positive = ("mass", "k_f", "f_max", "tau_motor", "imu_rate", "gyro_range", "acc_range")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"airframe.{name}", f"must be > 0, got {getattr(self, name)}")
        if any(j <= 0 for j in self.inertia):
            raise ParameterError("airframe.inertia", "every principal moment must be > 0")
        if len(self.motor_xy) != 4 or any(len(p) != 2 for p in self.motor_xy):
            raise ParameterError("airframe.motor_xy", "expected 4 (x, y) pairs")
        if any(abs(s) != 1.0 for s in self.motor_spin):
            raise ParameterError("airframe.motor_spin", "each spin must be +1 or -1")
        if self.c_tau < 0.0 or self.esc_startup < 0.0:
            raise ParameterError("airframe.c_tau", "c_tau and esc_startup must be >= 0")
        if self.thrust_to_weight < 1.0:
            raise ParameterError(
                "airframe.f_max",
                f"4 motors x {self.f_max:g} N cannot lift {self.mass:g} kg "
                f"(thrust-to-weight {self.thrust_to_weight:.2f} < 1)",
            )
        if abs(np.linalg.det(self.allocation_matrix())) < 1e-12:
            raise ParameterError("airframe.motor_xy", "rotor layout cannot produce all torques")

    @property
    def thrust_to_weight(self) -> float:
        """Total maximum thrust over weight [-]."""
        return 4.0 * self.f_max / (self.mass * G)

    @property
    def omega_max(self) -> float:
        """Rotor speed at ``f_max`` [rad/s]."""
        return math.sqrt(self.f_max / self.k_f)

    def allocation_matrix(self) -> npt.NDArray[np.float64]:
        """``A`` of (42) from the geometry: ``(tau_x, tau_y, tau_z, F) = A f`` (4 x 4)."""
        xy = np.asarray(self.motor_xy, dtype=np.float64)
        spin = np.asarray(self.motor_spin, dtype=np.float64)
        return np.array(
            [
                xy[:, 1],  # tau_x = sum y_i f_i
                -xy[:, 0],  # tau_y = -sum x_i f_i
                -spin * self.c_tau,  # tau_z = -sum spin_i c_tau f_i
                np.ones(4),  # F = sum f_i
            ]
        )

    def mixer_matrix(self) -> npt.NDArray[np.float64]:
        """``A^-1`` of (42): ``f = A^-1 (tau_x, tau_y, tau_z, F)``."""
        return np.asarray(np.linalg.inv(self.allocation_matrix()), dtype=np.float64)


def ardrone2() -> Airframe:
    """Parrot AR.Drone 2.0 with its indoor hull.

    Published values (SPEC section 3): mass 0.429 kg identified, inertia,
    per-axis arm 0.1785 m, thrust coefficient 8.048e-6 N/(rad/s)^2 and yaw drag
    coefficient 2.423e-7 N m/(rad/s)^2 from Li, TU Delft MSc thesis 2014
    (paparazzi ``AR_Drone2.xml`` quotes 0.420/0.380 kg hulls); maximum thrust
    about 2.0 N per motor (about 500 rad/s) from Benders 2021 (TU Delft); IMU 200
    Hz, gyro +-2000 deg/s, accelerometer +-4 g from the paparazzi ardrone2 driver;
    ultrasonic altimeter about 25 Hz, 0.2-6 m from the ardrone_autonomy docs.

    Calibrated to the paper (section VII.A, Fig. 6), because no published value
    fits it:

    * ``esc_startup = 1.0`` s: the motors are enabled at the launch detection
      (7.0 s) and the free fall ends when their thrust passes m alpha_a, at 8.1 s
      in Fig. 6; 1.0 s (plus the rotor lag) puts it at 8.02 s in paper-test-1.
      SPEC asks for this calibration; the earlier 0.5 s ended it at 7.63 s.
    * ``tau_motor = 0.015`` s, an *effective* rotor lag, half the published one.
      Published: about 0.03 s (Li 2014's motor model); paparazzi's AR.Drone 2 INDI
      airframe (``conf/airframes/tudelft/ardrone2_indi.xml``,
      ``STABILIZATION_INDI_ACT_DYN_P/Q/R = 0.06``) applies its first-order actuator
      model ``u_act += ACT_DYN (u_in - u_act)`` once per periodic step
      (``sw/airborne/firmwares/rotorcraft/stabilization/stabilization_indi_simple.c``,
      "first order actuator dynamics") at ``PERIODIC_FREQUENCY ?= 512`` Hz
      (``conf/firmwares/rotorcraft.makefile``): tau = -1 / (512 ln 0.94) = 31.6 ms.
      Why we depart: with Table I the small-error roll loop behind a first-order
      lag is stable only while tau < k_d / k_p = (K_d1 + 2 K_d2 / pi) / (2 K_p / pi)
      = 38.4 ms (Routh-Hurwitz on ``J tau s^3 + J s^2 + S k_d s + S k_p``), and at
      30 ms it rings at 6.5 Hz with a damping ratio of 0.008 (with the 200 Hz hold;
      0.06 without), ``tests/sim/test_attitude_damping.py``.  We looked for what
      made the authors' loop well damped (it handed over 0.4 s after the free fall,
      Fig. 6) and found no reading that does: (a) the actuator scaling cancels from
      the bound, and no torque scale from x0.05 to x2 lifts the damping at 30 ms
      above 0.07; (b) FL-AIR's actuator path is static: ``X4X8Multiplex_impl.cpp``
      ``Set`` sends ``trim + sqrtf(u)`` per motor, ``Bldc_impl.cpp`` ``UpdateFrom``
      ``power * Sat(value)``, ``ArDrone2Bldc_impl.cpp`` ``SetMotors`` a 9-bit value
      (``MAX_VALUE 0x1ff``) to the motor boards by paparazzi's protocol: no inner
      rate or speed loop that could add phase lead; (c) the AR.Drone's motor
      boards run open loop on that value, which is what the 30 ms measures; (d)
      the rotors' own rate damping (the paper's "passive trim of the angular
      speed"), about 0.009 N m s/rad by momentum theory, lifts the damping at 30
      ms to 0.06 only.  So the project keeps 15 ms (damping 0.21), says so as an
      *input* in the paper table, and shows the sensitivity in the open
      (:mod:`flightlog.run.sensitivity`): with the published 30 ms, paper-test-1 is
      recovered 2.9 s after its free fall instead of 0.7 s, paper-test-2 crashes
      from 20 ms on, and nothing recovers past the 38.4 ms bound.
      ``dataclasses.replace(ardrone2(), tau_motor=0.03)`` flies the published lag.

    Our estimates: the linear drag and the 30 deg sonar cone.
    """
    return Airframe()


AIRFRAMES = {"ardrone2": ardrone2}


def airframe_preset(name: str) -> Airframe:
    """An airframe preset by name (``ardrone2``)."""
    try:
        return AIRFRAMES[name]()
    except KeyError:
        known = sorted(AIRFRAMES)
        raise ParameterError("airframe", f"unknown preset {name!r} (known: {known})") from None


@dataclass(frozen=True, slots=True)
class ActuatorScaling:
    """Newtons (and N m) per unit of the control law's output.

    Table I was tuned in FL-AIR, whose motor commands are normalised (each motor
    in [0, 1], total thrust about ``4 f_max u``).  ``fl-air`` reproduces that: one
    thrust unit is ``4 f_max`` N, one roll/pitch torque unit is what a unit
    command on every motor gives, ``4 l f_max`` N m (1.43 N m for the AR.Drone),
    one yaw unit ``4 c_tau f_max`` N m (0.24 N m).  ``si`` is the identity.  The
    law's ``m g`` term in (8) is divided by ``thrust`` so hover is consistent.
    """

    name: str = "si"
    torque: Vec3T = (1.0, 1.0, 1.0)
    thrust: float = 1.0

    def __post_init__(self) -> None:
        if self.thrust <= 0 or any(s <= 0 for s in self.torque):
            raise ParameterError("scaling", "every scale must be > 0")

    @classmethod
    def si(cls) -> ActuatorScaling:
        """Law outputs are newtons and newton metres."""
        return cls()

    @classmethod
    def fl_air(cls, airframe: Airframe) -> ActuatorScaling:
        """FL-AIR's normalised motor commands for ``airframe`` (see class docstring)."""
        xy = np.abs(np.asarray(airframe.motor_xy))
        lever_x = float(np.mean(xy[:, 1]))
        lever_y = float(np.mean(xy[:, 0]))
        f4 = 4.0 * airframe.f_max
        return cls(
            name="fl-air",
            torque=(f4 * lever_x, f4 * lever_y, f4 * airframe.c_tau),
            thrust=f4,
        )


SCALINGS = ("fl-air", "si")

VARIANTS: dict[str, tuple[bool, bool]] = {
    # name: (short_blend, gated_handover)
    "paper-errata-gated": (True, True),
    "paper-errata": (True, False),
    "gated-handover": (False, True),
    "paper": (False, False),
    "robust": (True, True),  # old name of paper-errata-gated
    "short-blend": (True, False),  # old name of paper-errata
}
"""The controller's variants (SPEC section 2, "Variants"), the default first.

* ``paper-errata-gated`` (**the default**; old name ``robust``): the paper as its
  authors meant it, plus the handover gate.  Every equation with SPEC's readings,
  the shortest-arc treatment of (31)-(34) that section VII.A asks for ("the
  definition of q_j ensures the shortest rotation is tracked"): ``q_r``, ``q_j``
  and the error quaternion are put in the hemisphere of non-negative scalar part
  before the fractional powers and the log; and the integral of (40) only runs
  once the vehicle has been seen free of the hand after the launch (while gamma_mu >=
  0.5, a net ``controller.MIN_FREE_FALL`` = 0.1 s of free fall, gamma_a < 0.5, where a
  tick under the rotors' minimum thrust, below ``controller.kernel.GATE_ACC`` = 0.8 g,
  counts a third and a supported tick takes a third away: 0.1 s of free fall or 0.3 s
  of flight under thrust; issue 20), so gamma_R cannot leak in while the hand pushes,
  while the vehicle is handled, or on the ground after a landing, and a one-sample dip
  at an impact does not count.  Until issue 20 the gate waited for a contiguous 0.1 s
  of gamma_a < 0.5, which under thrust in the air (fast ESCs, motors running from the
  hand) fragments: on the 400 throws of ``sample_logs/sweeps/gate.toml`` (ESC start-up
  0.1-1.0 s, tau_motor 15-30 ms) the ungated ``paper-errata`` recovered 24 in flight
  that it never handed over on, none now (``sample_logs/sweeps/gate_decision.py``).
  Why the gate is in the default (numbers printed by
  ``sample_logs/sweeps/variant_decision.py``): on genuine throws it costs nothing
  (the 2000 random upward throws of ``sample_logs/sweeps/variants.toml``: 63.8 %
  recovered without a crash with it, 63.7 % without, one throw apart; median
  recovery 1.74 s either way), and it prevents every handover that is not one:
  of 400 variations of paper-test-1 knocked once while held (a handling spike
  that latches gamma_mu, as the AR.Drone bag has at 8.56 s), 92 % reach gamma_R >=
  0.5 in the hand without the gate (the throw then skips the recovery reference
  and the altitude ramp), none with it; on the real recordings gamma_R reaches
  0.5 before the first launch without the gate (test.ulg 4.18 s vs 6.59 s, ansfl
  path 1 0.60 s vs 1.13 s, path 7 0.25 s vs 1.23 s), never with it, and the
  AR.Drone's real drop at 21.4 s meets gamma_R = 1 without it, 0 with it; after
  paper-test-1's landing the touchdown knock handed over a second time on the
  ground without the gate (since the re-arm of (46) after a landing reset, issue
  21, the knock no longer raises gamma_mu, so neither variant does).  The
  shortest-arc treatment is what recovers throws: 16.2 % of the envelope with
  (31)-(34) as printed, 63.8 % with it.
* ``paper-errata`` (old name ``short-blend``): the shortest-arc treatment only.
* ``gated-handover``: the gate only, (31)-(34) as printed.
* ``paper``: every formula literally as printed, kept as an ablation.  Its
  failure: with ``q_usr`` exactly the identity and a tumble that leaves ``q``
  with a negative scalar part, (31) gives ``q_j = -1``, whose ``ln`` is 0 by (3),
  so (32) yields ``q_d = -q_r`` instead of Remark 2's ``q_r``: the error
  ``2 ln(q_d* (x) q)`` becomes a 2 pi rotation about an axis set by rounding and
  the level vehicle is flipped over (it crashes paper-test-2 0.9 s after
  thrust; ``tests/sim/test_paper_timeline.py`` documents it on a yaw spin).
"""

VARIANT_ALIASES: dict[str, str] = {"robust": "paper-errata-gated", "short-blend": "paper-errata"}
"""Older names that keep working; :class:`ControllerParams` stores the new one."""

DEFAULT_VARIANT = "paper-errata-gated"
"""The variant every entry point uses unless told otherwise."""


def canonical_variant(name: str) -> str:
    """The current name of a variant (an old alias maps to its new name)."""
    return VARIANT_ALIASES.get(name, name)


def _scaling_from(value: Any, airframe: Airframe) -> ActuatorScaling:
    if isinstance(value, ActuatorScaling):
        return value
    if value == "fl-air":
        return ActuatorScaling.fl_air(airframe)
    if value == "si":
        return ActuatorScaling.si()
    if isinstance(value, Mapping):
        return from_mapping(ActuatorScaling, value, prefix="scaling")
    raise ParameterError("scaling", f"expected one of {SCALINGS} or a table, got {value!r}")


_GROUPS = ("gains", "recovery", "airframe")
"""The parameter groups whose fields :meth:`ControllerParams.replace` takes by name."""


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Everything the deployment controller needs; the default is the paper's set-up.

    ``scaling`` may be given as a preset name (``"fl-air"``, ``"si"``); it is
    resolved against ``airframe`` on construction.
    """

    gains: Gains = field(default_factory=Gains)
    recovery: Recovery = field(default_factory=Recovery)
    airframe: Airframe = field(default_factory=ardrone2)
    scaling: ActuatorScaling | str = "fl-air"
    variant: str = DEFAULT_VARIANT

    def __post_init__(self) -> None:
        object.__setattr__(self, "scaling", _scaling_from(self.scaling, self.airframe))
        if self.variant not in VARIANTS:
            raise ParameterError("variant", f"unknown {self.variant!r} (known: {list(VARIANTS)})")
        object.__setattr__(self, "variant", canonical_variant(self.variant))
        f_min = self.F_min
        if f_min < self.airframe.mass * self.gains.alpha_a:
            warnings.warn(
                f"F_min = {f_min:.2f} N is below m alpha_a = "
                f"{self.airframe.mass * self.gains.alpha_a:.2f} N: an inverted vehicle keeps "
                "gamma_a ~ 0 and is never righted (raise recovery.F_min_weight)",
                FlightlogWarning,
                stacklevel=3,
            )

    @property
    def actuator_scaling(self) -> ActuatorScaling:
        """The resolved scaling (``scaling`` after construction is always one)."""
        assert isinstance(self.scaling, ActuatorScaling)
        return self.scaling

    @property
    def F_min(self) -> float:
        """Minimum thrust of (8) [N]."""
        return self.recovery.F_min_weight * self.airframe.mass * G

    @property
    def F_max(self) -> float:
        """Maximum total thrust [N]."""
        return self.recovery.F_max_fraction * 4.0 * self.airframe.f_max

    def replace(self, **changes: Any) -> ControllerParams:
        """A copy with some fields changed (``scaling`` re-resolved if the airframe changes).

        Besides the five fields (``gains``, ``recovery``, ``airframe``, ``scaling``,
        ``variant``), a field of one group may be named on its own or as
        ``"group.field"``: ``params.replace(alpha_mu=15)`` is
        ``params.replace(gains=dataclasses.replace(params.gains, alpha_mu=15))``.  An
        unknown name is a :class:`ParameterError` naming the groups and close names.
        """
        own = {f.name for f in dataclasses.fields(self)}
        groups: dict[str, dict[str, Any]] = {}
        for key in [k for k in changes if k not in own]:
            group, name = self._group_of(key)
            groups.setdefault(group, {})[name] = changes.pop(key)
        for group, values in groups.items():
            base = changes.get(group, getattr(self, group))
            changes[group] = dataclasses.replace(base, **values)
        if "airframe" in changes and "scaling" not in changes:
            changes["scaling"] = self.actuator_scaling.name
        return dataclasses.replace(self, **changes)

    def _group_of(self, key: str) -> tuple[str, str]:
        """``(group, field)`` of a flat or dotted parameter name, or a ParameterError."""
        import difflib

        names = {g: {f.name for f in dataclasses.fields(getattr(self, g))} for g in _GROUPS}
        if "." in key:
            group, _, name = key.partition(".")
            if group in names and name in names[group]:
                return group, name
        holders = [g for g, fields in names.items() if key in fields]
        if len(holders) == 1:
            return holders[0], key
        if len(holders) > 1:
            raise ParameterError(key, f"in {' and '.join(holders)}: name it as 'group.{key}'")
        every = [f"{g}.{n}" for g, fields in names.items() for n in sorted(fields)]
        flat = [n for fields in names.values() for n in fields]
        close = difflib.get_close_matches(key, flat + every, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        raise ParameterError(
            key,
            "not a field of ControllerParams (gains, recovery, airframe, scaling, variant) "
            f"nor of its groups {', '.join(_GROUPS)}{hint}",
        )

    def pack(self) -> npt.NDArray[np.float64]:
        """The flat parameter vector of the compiled kernel (:mod:`controller.layout`)."""
        g, r, a, s = self.gains, self.recovery, self.airframe, self.actuator_scaling
        p = np.zeros(L.N_PARAMS)
        p[L.P_ALPHA_A], p[L.P_BETA_A] = g.alpha_a, g.beta_a
        p[L.P_ALPHA_TH], p[L.P_BETA_TH] = g.alpha_theta, g.beta_theta
        p[L.P_ALPHA_OM], p[L.P_BETA_OM] = g.alpha_Omega, g.beta_Omega
        p[L.P_ALPHA_MU], p[L.P_BETA_MU], p[L.P_ZETA_MU] = g.alpha_mu, g.beta_mu, g.zeta_mu
        p[L.P_BETA_R], p[L.P_KPZ], p[L.P_KDZ] = g.beta_R, g.k_pz, g.k_dz
        p[L.P_KP : L.P_KP + 3] = g.K_p
        p[L.P_KD1 : L.P_KD1 + 3] = g.K_d1
        p[L.P_KD2 : L.P_KD2 + 3] = g.K_d2
        p[L.P_MASS] = a.mass
        p[L.P_J : L.P_J + 3] = a.inertia
        p[L.P_G] = G
        p[L.P_KF] = a.k_f
        p[L.P_FMIN], p[L.P_FMAX], p[L.P_FMOTOR] = self.F_min, self.F_max, a.f_max
        p[L.P_COS_MIN], p[L.P_ZMIN], p[L.P_VZR] = r.cos_min, r.z_min, r.v_zr
        p[L.P_TSCALE : L.P_TSCALE + 3] = s.torque
        p[L.P_FSCALE] = s.thrust
        p[L.P_MIXINV : L.P_MIXINV + 16] = a.mixer_matrix().ravel()
        short, gated = VARIANTS[self.variant]
        p[L.P_SHORT_BLEND], p[L.P_GATED_HANDOVER] = float(short), float(gated)
        p[L.P_Z_LAND], p[L.P_T_LAND], p[L.P_V_LAND] = r.z_land, r.t_land, r.v_land
        return p

    # ---- TOML --------------------------------------------------------------
    @classmethod
    def from_mapping(cls, data: Mapping[str, Any]) -> ControllerParams:
        """Build from a TOML-shaped mapping; unknown keys are errors naming the key."""
        known = {"gains", "recovery", "airframe", "scaling", "variant"}
        for key in data:
            if key not in known:
                raise ParameterError(key, f"unknown key (known keys: {', '.join(sorted(known))})")
        raw_air = data.get("airframe", "ardrone2")
        if isinstance(raw_air, str):
            airframe = airframe_preset(raw_air)
        elif isinstance(raw_air, Mapping):
            airframe = from_mapping(Airframe, raw_air, prefix="airframe")
        else:
            raise ParameterError("airframe", "expected a preset name or a table")
        variant = data.get("variant", DEFAULT_VARIANT)
        if not isinstance(variant, str):
            raise ParameterError("variant", f"expected a string, got {variant!r}")
        return cls(
            gains=from_mapping(Gains, data.get("gains", {}), prefix="gains"),
            recovery=from_mapping(Recovery, data.get("recovery", {}), prefix="recovery"),
            airframe=airframe,
            scaling=_scaling_from(data.get("scaling", "fl-air"), airframe),
            variant=variant,
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> ControllerParams:
        """Load a parameter file (see the module docstring for the layout)."""
        data = read_toml(path)
        try:
            return cls.from_mapping(data)
        except ParameterError as err:
            raise ParameterError(f"{path}: {err.key}", err.reason) from None

    def to_mapping(self) -> dict[str, Any]:
        """Every value, as a TOML-ready mapping that :meth:`from_mapping` reads back."""
        return {
            "variant": self.variant,
            "scaling": to_mapping(self.actuator_scaling),
            "gains": to_mapping(self.gains),
            "recovery": to_mapping(self.recovery),
            "airframe": to_mapping(self.airframe),
        }

    def to_toml(self, path: str | Path) -> None:
        """Save every value (a complete, self-describing parameter file)."""
        write_toml(path, self.to_mapping())

    def digest(self) -> str:
        """A short hash of every value (:meth:`to_mapping`), naming this exact controller.

        Two parameter sets share a digest exactly when they would fly the same:
        the variant, the gains, the recovery settings, the airframe and the scaling.
        """
        blob = json.dumps(self.to_mapping(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:12]
