"""What a simulated throw came to: the :class:`Outcome`, and its layout in the compiled loop.

The compiled runner fills a flat ``(N_OUT,)`` vector per vehicle (``O_*``
indices), so a sweep of thousands of throws never builds a Python object per
tick; :meth:`Outcome.from_vector` turns one row into the dataclass.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

O_RECOVERED = 0
O_T_RECOVERY = 1
O_ALT_LOST = 2
O_MIN_HEIGHT = 3
O_CRASHED = 4
O_IMPACT_SPEED = 5
O_SETTLED_ERR = 6
O_DIVERGED = 7
O_REASON = 8
O_T_RELEASE = 9
O_Z_RELEASE = 10
O_T_LAUNCH = 11
O_FF_START = 12
O_FF_END = 13
O_T_HANDOVER = 14
O_T_CONTACT = 15
O_T_THRUST = 16
O_LANDED = 17
O_T_LANDED = 18
O_RESETS = 19
O_MAX_RATE = 20
O_T_END = 21
O_N_TICKS = 22
N_OUT = 23

REASON_NONE = 0
REASON_NAN = 1
REASON_SPIN = 2
REASON_FLYAWAY = 3
REASONS = {
    REASON_NONE: "",
    REASON_NAN: "the state became NaN or infinite",
    REASON_SPIN: "the body rate exceeded the gyro's range (the controller is blind past it)",
    REASON_FLYAWAY: "the vehicle left a 1 km box around the release point",
}
FLYAWAY_DISTANCE = 1000.0
"""[m] beyond this from the origin the run counts as diverged."""


def _opt(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


@dataclass(frozen=True, slots=True)
class Outcome:
    """The result of one throw (times in s from the start of the run unless said otherwise).

    Attributes
    ----------
    recovered : gamma_R reached 0.5 after the release, before any crash.
    time_to_recovery : from release to gamma_R >= 0.5 [s] (None if not recovered).
    altitude_lost : release height minus the lowest true height before recovery [m].
    min_height : lowest true height between release and the pilot's landing [m].
    crashed : hit the ground too fast or too tilted (:class:`plant.scenario.Ground`).
    impact_speed : speed at the first ground contact after release [m/s] (None: none).
    settled_attitude_error : mean angle between ``q`` (true) and ``q_d`` over the
        settle window before the landing [rad] (None if not recovered by then).
    diverged, reason : the run stopped early because the state blew up.
    t_release, z_release : release time [s] and true height [m].
    t_launch : gamma_mu >= 0.5.  free_fall : (start, end) of the free fall after the
        release (gamma_a < 0.5), end None if it never ended.
    t_handover : first gamma_R >= 0.5 (at any time).
    t_contact : first ground contact after the release.  t_thrust : first rotor thrust.
    landed, t_landed : touched down softly after the pilot began the landing.
    resets : landing resets of the controller (section VI).
    max_rate : largest true |Omega| after the release [rad/s].
    t_end : time of the last tick (earlier than the duration if it diverged).
    """

    recovered: bool
    time_to_recovery: float | None
    altitude_lost: float | None
    min_height: float | None
    crashed: bool
    impact_speed: float | None
    settled_attitude_error: float | None
    diverged: bool
    reason: str
    t_release: float
    z_release: float | None
    t_launch: float | None
    free_fall: tuple[float | None, float | None]
    t_handover: float | None
    t_contact: float | None
    t_thrust: float | None
    landed: bool
    t_landed: float | None
    resets: int
    max_rate: float
    t_end: float

    @classmethod
    def from_vector(cls, o: FloatArray) -> Outcome:
        """Read one ``(N_OUT,)`` row written by the compiled runner."""
        return cls(
            recovered=bool(o[O_RECOVERED]),
            time_to_recovery=_opt(o[O_T_RECOVERY]),
            altitude_lost=_opt(o[O_ALT_LOST]),
            min_height=_opt(o[O_MIN_HEIGHT]),
            crashed=bool(o[O_CRASHED]),
            impact_speed=_opt(o[O_IMPACT_SPEED]),
            settled_attitude_error=_opt(o[O_SETTLED_ERR]),
            diverged=bool(o[O_DIVERGED]),
            reason=REASONS[int(o[O_REASON])],
            t_release=float(o[O_T_RELEASE]),
            z_release=_opt(o[O_Z_RELEASE]),
            t_launch=_opt(o[O_T_LAUNCH]),
            free_fall=(_opt(o[O_FF_START]), _opt(o[O_FF_END])),
            t_handover=_opt(o[O_T_HANDOVER]),
            t_contact=_opt(o[O_T_CONTACT]),
            t_thrust=_opt(o[O_T_THRUST]),
            landed=bool(o[O_LANDED]),
            t_landed=_opt(o[O_T_LANDED]),
            resets=int(o[O_RESETS]),
            max_rate=float(o[O_MAX_RATE]),
            t_end=float(o[O_T_END]),
        )

    @property
    def free_fall_duration(self) -> float | None:
        """Length of the free fall after release [s]."""
        a, b = self.free_fall
        return None if a is None or b is None else b - a

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["free_fall"] = list(self.free_fall)
        d["free_fall_duration"] = self.free_fall_duration
        return d

    def summary(self) -> str:
        """A few human lines."""

        def f(v: float | None, unit: str = "s") -> str:
            return "none" if v is None else f"{v:.3f} {unit}"

        if self.diverged:
            head = f"DIVERGED at {self.t_end:.3f} s: {self.reason}"
        elif self.crashed:
            head = f"CRASHED at {f(self.t_contact)}, impact {f(self.impact_speed, 'm/s')}"
        elif self.recovered:
            head = f"recovered {f(self.time_to_recovery)} after release"
        else:
            head = "not recovered"
        return "\n".join(
            [
                head,
                f"release {self.t_release:.3f} s at {f(self.z_release, 'm')}; launch detected "
                f"{f(self.t_launch)}; first thrust {f(self.t_thrust)}",
                f"free fall {f(self.free_fall[0])} to {f(self.free_fall[1])} "
                f"({f(self.free_fall_duration)})",
                f"altitude lost {f(self.altitude_lost, 'm')}, "
                f"min height {f(self.min_height, 'm')}, "
                f"settled attitude error {f(self.settled_attitude_error, 'rad')}",
                f"ground contact after release {f(self.t_contact)}; landed {f(self.t_landed)}; "
                f"resets {self.resets}",
            ]
        )
