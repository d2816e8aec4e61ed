"""Parameters of the throw-mode contenders: frozen dataclasses under the projects' own names.

:class:`ArduPilotThrow` and :class:`Px4Throw` hold the throw logic's parameters
with ArduPilot's and PX4's names and defaults, and the gains of their cascaded
loops (:class:`Cascade`, tuned for the ``ardrone2`` airframe as
:mod:`sim.contenders.control` explains); :class:`Gps` the GPS receiver of the
"GPS" setting.  ``pack`` lays a strategy out as the contender vector
(:mod:`sim.contenders.layout`) the compiled loop reads; :func:`paper_vector` is
the vector that selects the paper's controller.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from controller.config import from_mapping, to_mapping
from controller.errors import ParameterError
from sim.contenders import layout as C

FloatArray = npt.NDArray[np.float64]
Vec3T = tuple[float, float, float]
DEG = math.pi / 180.0


@dataclass(frozen=True, slots=True)
class Gps:
    """The GPS receiver: white position and velocity noise per horizontal axis, a fix rate.

    The defaults are a small u-blox M8-class receiver in open sky (about 0.5 m
    position and 0.1 m/s velocity standard deviation, 5 Hz).  Latency and the
    errors' time correlation are not modelled.
    """

    position_noise: float = 0.5
    velocity_noise: float = 0.1
    rate: float = 5.0

    def __post_init__(self) -> None:
        if self.position_noise < 0 or self.velocity_noise < 0:
            raise ParameterError("gps", "noise must be >= 0")
        if not self.rate > 0:
            raise ParameterError("gps.rate", f"must be > 0, got {self.rate!r}")


@dataclass(frozen=True, slots=True)
class Cascade:
    """Gains and limits of the cascaded loops (:mod:`sim.contenders.control`), SI units.

    Attributes
    ----------
    angle_p : angle loop per body axis [1/s].  rate_p, rate_i, rate_d : rate PID
        [1/s, 1/s^2, -].  rate_max : body-rate limit [rad/s].  rate_imax : rate
        integrator limit [rad/s^2].  yaw_weight : weight of the heading error.
    z_p, vz_p, vz_i : height loop [1/s, 1/s, 1/s^2]; vz_up, vz_dn : speed limits [m/s];
        vz_imax : its integrator limit [m/s^2]; az_max : vertical acceleration limit
        [m/s^2], on the loop's output only with ``az_clamp`` (else the collective's
        limits bound it, as in both firmwares).
    xy_p, vxy_p, vxy_i, vxy_max : position loop; tilt_max : tilt limit [rad].
    """

    angle_p: Vec3T = (4.5, 4.5, 4.5)
    rate_p: Vec3T = (18.0, 18.0, 6.0)
    rate_i: Vec3T = (18.0, 18.0, 6.0)
    rate_d: Vec3T = (0.0, 0.0, 0.0)
    rate_max: Vec3T = (360 * DEG, 360 * DEG, 360 * DEG)
    rate_imax: float = 100.0
    yaw_weight: float = 1.0
    z_p: float = 1.0
    vz_p: float = 5.0
    vz_i: float = 1.0
    vz_up: float = 2.5
    vz_dn: float = 2.5
    vz_imax: float = 10.0
    az_max: float = 7.5
    az_clamp: bool = False
    xy_p: float = 1.0
    vxy_p: float = 2.0
    vxy_i: float = 1.0
    vxy_max: float = 5.0
    tilt_max: float = 30 * DEG


ARDUPILOT_CASCADE = Cascade()
"""ArduPilot's defaults where SI (ATC_ANG_*_P 4.5, PSC_POSZ_P 1, PSC_VELZ_P 5, PSC_POSXY_P 1,
PSC_VELXY_P 2, PSC_VELXY_I 1, ANGLE_MAX 30 deg, BRAKE_MODE_SPEED_Z 2.5 m/s and
BRAKE_MODE_DECEL_RATE 7.5 m/s^2, the limits Throw mode sets, ``mode_throw.cpp`` 22-28;
the velocity integrator's POSCONTROL_VEL_Z_IMAX 1000 cm/s^2, ``AC_PosControl.cpp`` 15);
the acceleration limit shapes the velocity target only, the velocity loop's output
is thrust-limited (``AC_PosControl.cpp`` 1079-1104); rate loops ours."""

PX4_CASCADE = Cascade(
    angle_p=(6.5, 6.5, 2.8),
    rate_max=(220 * DEG, 220 * DEG, 200 * DEG),
    yaw_weight=0.4,
    z_p=1.0,
    vz_p=4.0,
    vz_i=2.0,
    vz_up=3.0,
    vz_dn=1.5,
    vz_imax=9.81,
    az_max=4.0,
    xy_p=0.95,
    vxy_p=1.8,
    vxy_i=0.4,
    vxy_max=10.0,
    tilt_max=45 * DEG,
)
"""PX4's defaults (MC_ROLL_P/MC_PITCH_P 6.5, MC_YAW_P 2.8, MC_ROLLRATE_MAX 220 deg/s,
MC_YAWRATE_MAX 200 deg/s, MC_YAW_WEIGHT 0.4, MPC_Z_P 1, MPC_Z_VEL_P_ACC 4,
MPC_Z_VEL_I_ACC 2, MPC_Z_VEL_MAX_UP 3, MPC_Z_VEL_MAX_DN 1.5, MPC_ACC_UP_MAX 4,
MPC_XY_P 0.95, MPC_XY_VEL_P_ACC 1.8, MPC_XY_VEL_I_ACC 0.4, MPC_VEL_MANUAL 10,
MPC_TILTMAX_AIR 45 deg); the vertical integrator within 1 g and no acceleration clamp:
``PositionControl::_velocityControl`` limits by thrust (PositionControl.cpp 140-170;
MPC_ACC_UP_MAX shapes the sticks' trajectory, which is at rest here); rate loops ours."""


def _cascade(cp: FloatArray, c: Cascade) -> None:
    cp[C.CP_ANG_P : C.CP_ANG_P + 3] = c.angle_p
    cp[C.CP_RATE_P : C.CP_RATE_P + 3] = c.rate_p
    cp[C.CP_RATE_I : C.CP_RATE_I + 3] = c.rate_i
    cp[C.CP_RATE_D : C.CP_RATE_D + 3] = c.rate_d
    cp[C.CP_RATE_MAX : C.CP_RATE_MAX + 3] = c.rate_max
    cp[C.CP_RATE_IMAX], cp[C.CP_YAW_W] = c.rate_imax, c.yaw_weight
    cp[C.CP_Z_P], cp[C.CP_VZ_P], cp[C.CP_VZ_I] = c.z_p, c.vz_p, c.vz_i
    cp[C.CP_VZ_UP], cp[C.CP_VZ_DN], cp[C.CP_AZ_MAX] = c.vz_up, c.vz_dn, c.az_max
    cp[C.CP_VZ_IMAX], cp[C.CP_AZ_CLAMP] = c.vz_imax, 1.0 if c.az_clamp else 0.0
    cp[C.CP_XY_P], cp[C.CP_VXY_P], cp[C.CP_VXY_I] = c.xy_p, c.vxy_p, c.vxy_i
    cp[C.CP_VXY_MAX], cp[C.CP_TILT_MAX] = c.vxy_max, c.tilt_max


def _base(kind: int, gps_on: bool, gps: Gps) -> FloatArray:
    cp = np.zeros(C.N_CP)
    cp[C.CP_KIND] = kind
    cp[C.CP_GPS] = 1.0 if gps_on else 0.0
    cp[C.CP_GPS_PERIOD] = 1.0 / gps.rate
    cp[C.CP_GPS_POS_NOISE], cp[C.CP_GPS_VEL_NOISE] = gps.position_noise, gps.velocity_noise
    cp[C.CP_V_LAND] = 0.5
    return cp


@dataclass(frozen=True, slots=True)
class ArduPilotThrow:
    """ArduPilot Copter's Throw mode (:mod:`sim.contenders.ardupilot`), ArduPilot's defaults.

    Attributes
    ----------
    THROW_TYPE : 0 upward throw, 1 drop.
    THROW_MOT_START : 0 motors stopped while waiting, 1 spinning slowly (MOT_SPIN_ARM).
    THROW_ALT_ACSND, THROW_ALT_DCSND : height gained (upward) or lost (drop) in the
        height-stabilise stage [m].
    MOT_SPOOL_TIME : [s] the ground-idle ramp from stopped to MOT_SPIN_MIN (and the
        spool-up's step).  MOT_SPIN_MIN, MOT_SPIN_ARM : actuator outputs where the
        thrust starts, and armed-and-spinning [0-1].
    setting : ``"classic"`` (ArduPilot master) or ``"2026"`` (pull request #32475,
        still open upstream).
    speed_gate : ``"source"`` (free fall or speed, ``mode_throw.cpp`` 295, the
        default) or ``"documented"`` (speed and free fall, as the wiki says).
    cascade : the loops' gains.
    """

    THROW_TYPE: int = 0
    THROW_MOT_START: int = 0
    THROW_ALT_ACSND: float = 3.0
    THROW_ALT_DCSND: float = 1.0
    MOT_SPOOL_TIME: float = 0.5
    MOT_SPIN_MIN: float = 0.15
    MOT_SPIN_ARM: float = 0.10
    setting: str = "classic"
    speed_gate: str = "source"
    cascade: Cascade = field(default_factory=lambda: ARDUPILOT_CASCADE)

    name = "ardupilot-throw"
    THROW_HIGH_SPEED = 5.0
    """[m/s] fixed in ArduPilot (not a parameter)."""
    THROW_VERTICAL_SPEED = 0.5
    """[m/s] fixed in ArduPilot."""
    IDLE_THRUST = 0.01
    """Thrust of a rotor at MOT_SPIN_MIN, fraction of its maximum: ours
    (:func:`sim.contenders.ardupilot.idle_thrust`); the firmware's curve says 0 there."""

    def __post_init__(self) -> None:
        if self.THROW_TYPE not in (0, 1):
            raise ParameterError("THROW_TYPE", f"0 (upward) or 1 (drop), got {self.THROW_TYPE!r}")
        if self.THROW_MOT_START not in (0, 1):
            raise ParameterError("THROW_MOT_START", f"0 or 1, got {self.THROW_MOT_START!r}")
        if self.setting not in ("classic", "2026"):
            raise ParameterError("setting", f"'classic' or '2026', got {self.setting!r}")
        if self.speed_gate not in ("documented", "source"):
            raise ParameterError("speed_gate", f"'documented' or 'source', got {self.speed_gate!r}")
        if self.MOT_SPOOL_TIME < 0:
            raise ParameterError("MOT_SPOOL_TIME", "must be >= 0")
        if not 0.0 < self.MOT_SPIN_MIN <= 0.3:  # AP_MotorsMulticopter.cpp 801-803
            raise ParameterError("MOT_SPIN_MIN", f"must be in (0, 0.3], got {self.MOT_SPIN_MIN!r}")
        if not 0.0 <= self.MOT_SPIN_ARM <= self.MOT_SPIN_MIN:  # ibid. 805
            raise ParameterError("MOT_SPIN_ARM", "must be in [0, MOT_SPIN_MIN]")

    def pack(self, gps_on: bool = True, gps: Gps | None = None) -> FloatArray:
        """The contender vector ``(N_CP,)``."""
        cp = _base(C.KIND_ARDUPILOT, gps_on, gps or Gps())
        _cascade(cp, self.cascade)
        cp[C.CP_SPIN_MIN], cp[C.CP_SPIN_ARM] = self.MOT_SPIN_MIN, self.MOT_SPIN_ARM
        cp[C.CP_SPOOL_TIME] = self.MOT_SPOOL_TIME
        cp[C.CP_HIGH_SPEED], cp[C.CP_VERT_SPEED] = self.THROW_HIGH_SPEED, self.THROW_VERTICAL_SPEED
        cp[C.CP_THROW_TYPE], cp[C.CP_MOT_START] = self.THROW_TYPE, self.THROW_MOT_START
        cp[C.CP_ALT_ACSND], cp[C.CP_ALT_DCSND] = self.THROW_ALT_ACSND, self.THROW_ALT_DCSND
        cp[C.CP_NEWER] = 1.0 if self.setting == "2026" else 0.0
        cp[C.CP_SPEED_AND] = 1.0 if self.speed_gate == "documented" else 0.0
        cp[C.CP_UPRIGHT_THR] = 0.5
        cp[C.CP_IDLE_THRUST] = self.IDLE_THRUST
        return cp


@dataclass(frozen=True, slots=True)
class Px4Throw:
    """PX4's multicopter throw launch (:mod:`sim.contenders.px4`), PX4's defaults.

    Attributes
    ----------
    COM_THROW_SPEED : [m/s] speed above which a throw is detected.
    MPC_THR_MIN, MPC_THR_MAX : collective thrust limits in flight [fraction].
    MPC_THR_XY_MARG : horizontal thrust kept when the vertical saturates [fraction].
    MPC_HOLD_MAX_Z : [m/s] below this vertical speed the altitude is locked.
    cascade : the loops' gains.
    """

    COM_THROW_SPEED: float = 5.0
    MPC_THR_MIN: float = 0.12
    MPC_THR_MAX: float = 1.0
    MPC_THR_XY_MARG: float = 0.3
    MPC_HOLD_MAX_Z: float = 0.6
    cascade: Cascade = field(default_factory=lambda: PX4_CASCADE)

    name = "px4-throw"

    def __post_init__(self) -> None:
        if self.COM_THROW_SPEED < 0:
            raise ParameterError("COM_THROW_SPEED", "must be >= 0")
        if not 0.0 <= self.MPC_THR_MIN < self.MPC_THR_MAX <= 1.0:
            raise ParameterError("MPC_THR_MIN", "need 0 <= MPC_THR_MIN < MPC_THR_MAX <= 1")

    def pack(self, gps_on: bool = True, gps: Gps | None = None) -> FloatArray:
        """The contender vector ``(N_CP,)``."""
        cp = _base(C.KIND_PX4, gps_on, gps or Gps())
        _cascade(cp, self.cascade)
        cp[C.CP_HIGH_SPEED] = self.COM_THROW_SPEED
        cp[C.CP_THR_MIN] = self.MPC_THR_MIN
        cp[C.CP_THR_MAX] = self.MPC_THR_MAX
        cp[C.CP_THR_XY_MARG] = self.MPC_THR_XY_MARG
        cp[C.CP_HOLD_Z] = self.MPC_HOLD_MAX_Z
        return cp


Strategy = ArduPilotThrow | Px4Throw
STRATEGIES: dict[str, type[ArduPilotThrow] | type[Px4Throw]] = {
    "ardupilot-throw": ArduPilotThrow,
    "px4-throw": Px4Throw,
}
"""Contender name -> its parameter class."""


def strategy_from(
    name: str, settings: Mapping[str, Any] | None = None, prefix: str = ""
) -> Strategy:
    """A strategy by name with ``settings`` (its parameters by name) applied."""
    if name not in STRATEGIES:
        raise ParameterError(prefix or "contender", f"unknown {name!r} (known: {list(STRATEGIES)})")
    return from_mapping(STRATEGIES[name], dict(settings or {}), prefix=prefix)


def strategy_mapping(s: Strategy) -> dict[str, Any]:
    """Every parameter of ``s``, TOML-ready, with its name."""
    return {"contender": s.name, **to_mapping(s)}


def applicable(cp: FloatArray) -> bool:
    """Whether the strategy of contender vector ``cp`` can fly this throw at all.

    ArduPilot's Throw mode cannot be entered or armed without a position
    (``ModeThrow::requires_GPS()``, ArduCopter ``mode.h`` 1793, ``mode.cpp`` 304-309):
    its throws without GPS are "not applicable" (:data:`sim.outcome.NOT_APPLICABLE`),
    except drops in the 2026 setting (PR #32475's GPS-free drops).  PX4 flies without a
    position in Altitude mode, the paper's controller needs none: always applicable.
    """
    if int(cp[C.CP_KIND]) != C.KIND_ARDUPILOT or cp[C.CP_GPS] != 0.0:
        return True
    return bool(cp[C.CP_NEWER] != 0.0 and cp[C.CP_THROW_TYPE] != 0.0)


def paper_vector() -> FloatArray:
    """The contender vector that selects the paper's deployment controller."""
    cp = np.zeros(C.N_CP)
    cp[C.CP_KIND] = C.KIND_PAPER
    return cp
