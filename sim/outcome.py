"""What a simulated throw came to: the :class:`Outcome`, and its layout in the compiled loop.

The compiled runner fills a flat ``(N_OUT,)`` vector per vehicle (``O_*``
indices), so a sweep of thousands of throws never builds a Python object per
tick; :meth:`Outcome.from_vector` turns one row into the dataclass.

:func:`classify` puts a throw in exactly one of :data:`CATEGORIES` from four
facts any contender's run has (launch detected, recovered, crashed, diverged):
the console, the report and every figure and table of a sweep use it, so their
percentages are the same numbers and add up to 100 %.  :func:`ground_from_phase`
reads ground contact, impact, crash and landing from a per-tick plant phase (the
closed loop's record, or a simulated log's truth stream).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from controller.events import GroundContact
from plant import layout as X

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


RECOVERED = "recovered and flew on"
RECOVERED_CRASHED = "recovered, then crashed"
CRASHED = "crashed before recovery"
NOT_RECOVERED = "not recovered, no crash"
NO_LAUNCH = "no launch detected"
DIVERGED = "diverged"
NOT_APPLICABLE = "not applicable"
CATEGORIES = (
    RECOVERED, RECOVERED_CRASHED, CRASHED, NOT_RECOVERED, NO_LAUNCH, DIVERGED, NOT_APPLICABLE
)  # fmt: skip
"""Exclusive outcome categories, best first. A throw is the first that applies of: not
applicable (the strategy cannot fly it at all: ArduPilot's Throw mode cannot be armed
without a position, :func:`sim.contenders.applicable`; neither success nor failure, left out
of the success shares); diverged (the simulation stopped: NaN, spin past the gyro,
fly-away); no launch detected (the motors never started); recovered, then crashed (gamma_R
>= 0.5 after the release, then a touchdown faster than the ground's crash speed or too
tilted); recovered and flew on; crashed before recovery; not recovered, no crash (still
tumbling or falling at the end, or a soft touchdown without a handover)."""


def classify(
    recovered: Any, crashed: Any, diverged: Any, launched: Any, applicable: Any = True
) -> npt.NDArray[np.str_] | str:
    """The :data:`CATEGORIES` entry of each throw (bool scalars or ``(N,)`` arrays).

    The one definition behind every outcome percentage; contender-agnostic: it
    needs only whether the strategy could fly the throw at all, a launch was
    detected, a recovery reached, a crash or a divergence happened.
    """
    rec, cr, dv, la = (np.asarray(x, dtype=bool) for x in (recovered, crashed, diverged, launched))
    ap = np.broadcast_to(np.asarray(applicable, dtype=bool), rec.shape)
    out = np.select(
        [~ap, dv, ~la, rec & cr, rec, cr],
        [NOT_APPLICABLE, DIVERGED, NO_LAUNCH, RECOVERED_CRASHED, RECOVERED, CRASHED],
        default=NOT_RECOVERED,
    )
    return str(out) if out.ndim == 0 else out


def contact_between(
    t: FloatArray, z: FloatArray, v: FloatArray, k: int
) -> tuple[float, float | None]:
    """Time [s] and speed [m/s] of a ground contact first seen at tick ``k``.

    The plant zeroes the velocity on contact, so both are extrapolated from the
    last two ticks in flight (``k - 2``, ``k - 1``): their velocity change gives
    the acceleration ``a`` (gravity and thrust), and the path
    ``z + v_z s + a_z s^2 / 2`` is followed down to the ground (``z = 0``), at
    most to tick ``k``.  Exact in free fall, whatever the ticks' spacing; with
    only one tick before, the contact is at tick ``k`` with that tick's speed.
    """
    if k < 1:
        return float(t[k]), None
    v1 = v[k - 1]
    if k < 2 or not np.isfinite(v[k - 2]).all():
        return float(t[k]), _opt(float(np.linalg.norm(v1)))
    h = float(t[k - 1] - t[k - 2])
    acc = (v1 - v[k - 2]) / h if h > 0 else np.zeros(3)
    span = float(t[k] - t[k - 1])
    z1, vz, az = float(z[k - 1]), float(v1[2]), float(acc[2])
    if abs(az) > 1e-12:
        roots = np.atleast_1d(np.roots([0.5 * az, vz, z1]))
    else:
        roots = np.array([-z1 / vz]) if vz else np.array([span])
    real = [float(r.real) for r in roots if abs(r.imag) < 1e-12 and r.real >= 0]
    s = min(min(real, default=span), span)
    return float(t[k - 1]) + s, _opt(float(np.linalg.norm(v1 + acc * s)))


def ground_from_phase(
    t: FloatArray,
    phase: FloatArray,
    z: FloatArray,
    v: FloatArray,
    t_recovered: float | None = None,
) -> GroundContact | None:
    """Ground contact, impact, crash and landing from a per-tick plant phase.

    ``phase`` holds :mod:`plant.layout` ``PHASE_*`` codes on the ticks ``t`` [s];
    ``z`` [m] and ``v`` ``(N, 3)`` [m/s] are the true height and velocity there.
    Contact times and the impact speed come from :func:`contact_between`, so a
    truth stream decimated to 25 Hz still dates the contact to the millisecond in
    free fall.  A landing is a soft
    touchdown at or after ``t_recovered`` (the pilot's landing).  None when the
    vehicle is never released (no flight phase).
    """
    ph = np.rint(np.asarray(phase, dtype=np.float64)).astype(np.int64)
    flying = np.flatnonzero(ph == X.PHASE_FLIGHT)
    if not len(flying):
        return None
    k_rel = int(flying[0])
    was_flying = ph[k_rel:-1] == X.PHASE_FLIGHT
    nxt = ph[k_rel + 1 :]
    contacts = np.flatnonzero(was_flying & ((nxt == X.PHASE_GROUND) | (nxt == X.PHASE_CRASHED)))
    contacts = contacts + k_rel + 1
    crash = np.flatnonzero(ph[k_rel:] == X.PHASE_CRASHED)
    k_crash = k_rel + int(crash[0]) if len(crash) else None
    t_rec = -math.inf if t_recovered is None else t_recovered
    at = {int(k): contact_between(t, z, v, int(k)) for k in contacts}
    soft = [int(k) for k in contacts if ph[k] == X.PHASE_GROUND and at[int(k)][0] >= t_rec]
    k0 = int(contacts[0]) if len(contacts) else None
    landed = bool(soft) and t_recovered is not None
    return GroundContact(
        source="truth stream",
        t_release=float(t[k_rel]),
        t_contact=None if k0 is None else at[k0][0],
        impact_speed=None if k0 is None else at[k0][1],
        crashed=k_crash is not None,
        t_crash=None if k_crash is None else at.get(k_crash, (float(t[k_crash]), None))[0],
        landed=landed,
        t_landed=at[soft[0]][0] if landed else None,
    )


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
    applicable : whether the strategy could fly the throw at all
        (:func:`sim.contenders.applicable`; the simulation runs either way).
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
    applicable: bool = True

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
    def category(self) -> str:
        """This throw's entry in :data:`CATEGORIES` (see :func:`classify`)."""
        launched = self.t_launch is not None
        return str(classify(self.recovered, self.crashed, self.diverged, launched, self.applicable))

    def ground(self, t: FloatArray | None = None, phase: FloatArray | None = None) -> GroundContact:
        """What the ground did, for :meth:`controller.Trace.with_ground`.

        ``t``, ``phase``: the recorded per-tick plant phase, when there is one; it
        dates a crash that follows a soft first contact (the outcome keeps the first
        contact only).
        """
        t_crash = self.t_contact if self.crashed else None
        if self.crashed and t is not None and phase is not None and len(t) > 1:
            k = np.flatnonzero(np.rint(phase) == X.PHASE_CRASHED)
            tick = float(np.median(np.diff(t)))
            if len(k) and (self.t_contact is None or t[k[0]] - self.t_contact > 1.5 * tick):
                t_crash = float(t[k[0]])  # a later contact than the first one crashed it
        return GroundContact(
            source="plant",
            t_release=self.t_release,
            t_contact=self.t_contact,
            impact_speed=self.impact_speed,
            crashed=self.crashed,
            t_crash=t_crash,
            landed=self.landed,
            t_landed=self.t_landed,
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
        d["category"] = self.category
        return d

    def summary(self) -> str:
        """A few human lines."""

        def f(v: float | None, unit: str = "s") -> str:
            return "none" if v is None else f"{v:.3f} {unit}"

        if self.diverged:
            head = f"DIVERGED at {self.t_end:.3f} s: {self.reason}"
        elif self.crashed:
            head = f"CRASHED at {f(self.t_contact)}, impact {f(self.impact_speed, 'm/s')}"
            if self.recovered:
                head += f", after recovering {f(self.time_to_recovery)} after release"
        elif self.recovered:
            head = f"recovered {f(self.time_to_recovery)} after release"
        else:
            head = "not recovered"
        head += f" [{self.category}]"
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
