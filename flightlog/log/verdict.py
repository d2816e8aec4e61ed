"""What a log shows, before any controller event: a throw, a drop, a powered flight, ...

Most logs a user points flightlog at are not hand launches.  :func:`judge` reads a
:class:`~flightlog.log.types.FlightLog` (data only: no controller run, no report) and
returns a :class:`Verdict`: one of :data:`KINDS`, a confidence, and the evidence,
each line naming where it comes from:

* **the log's own words**: flight modes (ArduPilot ``MODE``, THROW = 18), logged
  messages (PX4 "Takeoff detected" / "Landing detected", ArduPilot "Throttle armed",
  "Starting height reached"), ArduPilot ``EV`` records (ARMED, NOT_LANDED,
  LAND_COMPLETE, DISARMED), PX4 ``vehicle_status`` arming, the simulator's provenance note;
* **motor outputs**, where logged (ArduPilot ``RCOU``, MAVLink ``SERVO_OUTPUT_RAW``:
  the ``controller`` stream's ``u_i``): running (mean above :data:`MOTOR_ON`) or not;
* **altitude and vertical speed**: a climb of :data:`CLIMB` above the log's ground
  level held for :data:`CLIMB_HOLD` is a vehicle in the air;
* **the IMU**: free falls (smoothed ``|a|`` below :data:`FALL_ACC` for at least
  :data:`controller.MIN_FREE_FALL`), each checked against a ballistic fall (enough
  samples to be one; where the log has a vertical speed, it must drop by about
  ``g T``), the hand push before it and the impact after it; rotor vibration; hand
  motion (body rates while not flying); a still IMU.

The decision (:func:`judge`), in order: the log says THROW -> throw; a checked fall
after a push that ends without an impact or with the motors coming on -> throw;
the log's words, the motor outputs or a climb say the vehicle flew -> powered flight;
motors running without a climb -> bench; a checked fall ending in an impact with the
motors off -> drop (inside a log of hand motion: handling, the drop noted); hand
motion -> handling; a still IMU -> bench (static); nothing to judge -> none.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import MIN_FREE_FALL
from flightlog.log.columns import ACC, GYRO, column, moving_mean, row_norm
from flightlog.log.types import MOTOR_COMMANDS, FlightLog

FloatArray = npt.NDArray[np.float64]


KINDS = ("throw", "drop", "powered flight", "handling", "bench", "none")
"""Every verdict: a hand launch (motors off, then on); a fall with the motors off that
ends in an impact; a flight under power (take-off, landing); a vehicle handled or
carried with the motors off; a vehicle on the bench or standing still; nothing to judge."""

G = 9.80665
FALL_ACC = 3.0
"""[m/s^2] Smoothed |a| below this is a free fall (0.3 g: a falling body reads 0)."""
SMOOTH = 0.05
"""[s] Moving-average window on |a| before the free-fall test (rotor vibration)."""
MIN_FALL_SAMPLES = 5
"""A free fall needs at least this many IMU samples inside it to be one (a 2.7 Hz
telemetry IMU has two samples in 0.7 s: that is no evidence of a fall)."""
PUSH_ACC = 1.5 * G
"""[m/s^2] |a| above this within :data:`PUSH_WINDOW` before a fall is a hand push."""
PUSH_WINDOW = 1.0
IMPACT_ACC = 3.0 * G
"""[m/s^2] |a| above this within :data:`IMPACT_WINDOW` after a fall is an impact (a catch
or the ground); motors that catch a fall raise |a| smoothly, to about g."""
IMPACT_WINDOW = 0.2
BALLISTIC_TOL = 0.5
"""Relative slack on the vertical speed change ``-g T`` of a checked fall."""
MOTOR_ON = 0.05
"""Mean normalised motor command above this is motors running (0 = idle pulse)."""
MOTOR_HOLD = 2.0
"""[s] Motors running this long in total count as evidence."""
CLIMB = 1.5
"""[m] Altitude above the log's ground level (its 5th percentile) that means airborne."""
CLIMB_HOLD = 2.0
"""[s] ... held this long in total."""
VIBRATION = 1.0
"""[m/s^2] RMS of |a| minus its 0.1 s moving average above this is rotor vibration
(median over the log; a still or hand-held airframe reads about 0.1)."""
HANDLING_RATE = 0.5
"""[rad/s] Body rate above this, while not flying, is the vehicle moved by hand."""
HANDLING_HOLD = 1.0
"""[s] ... for this long in total."""
STILL_RATE = 0.1
"""[rad/s] Body rate below this (for 90% of the log) is a vehicle standing still."""

FLIGHT_WORDS = re.compile(
    r"takeoff detected|landing detected|throttle armed|starting height reached|"
    r"takeoff height|transition (started|done)|disarmed by landing|\barmed\b",
    re.IGNORECASE,
)
"""Logged messages that only a vehicle that flies (or is armed to) sends."""
THROW_WORDS = re.compile(r"\bthrow", re.IGNORECASE)
FLIGHT_EV = {"NOT_LANDED", "LAND_COMPLETE", "LAND_COMPLETE_MAYBE", "ARMED", "AUTO_ARMED"}
"""ArduPilot EV records (``AP_Logger`` LogEvent ids) of an armed vehicle that flew."""


@dataclass(frozen=True, slots=True)
class Fall:
    """One free fall in the IMU, with what was checked about it (times in s)."""

    start: float
    end: float
    samples: int
    push: float | None  # peak |a| [m/s^2] of the push before, when above PUSH_ACC
    impact: float | None  # peak |a| [m/s^2] after, when above IMPACT_ACC
    dv: float | None  # measured vertical speed change [m/s], when the log has z_dot
    motors: bool | None  # motors running during the fall (None: not logged)
    motors_after: bool | None  # motors running within 1 s after it

    @property
    def duration(self) -> float:
        """[s]"""
        return self.end - self.start

    @property
    def sampled(self) -> bool:
        """Enough IMU samples to be a fall."""
        return self.samples >= MIN_FALL_SAMPLES

    @property
    def ballistic(self) -> bool | None:
        """The vertical speed dropped by about ``g T`` (None: no vertical speed logged)."""
        if self.dv is None:
            return None
        want = -G * self.duration
        return abs(self.dv - want) <= BALLISTIC_TOL * abs(want)

    @property
    def checked(self) -> bool:
        """A fall a person would call one: sampled, ballistic where that can be checked,
        and not under power."""
        return self.sampled and self.ballistic is not False and self.motors is not True

    def text(self) -> str:
        """One line of evidence."""
        bits = [f"{self.samples} IMU samples"]
        if self.dv is not None:
            bits.append(
                f"vertical speed {self.dv:+.2f} m/s against {-G * self.duration:+.2f} m/s "
                f"ballistic ({'consistent' if self.ballistic else 'not a free fall'})"
            )
        if self.push is not None:
            bits.append(f"push before it (peak {self.push:.1f} m/s^2)")
        if self.impact is not None:
            bits.append(f"impact after it (peak {self.impact:.1f} m/s^2)")
        if self.motors is not None:
            bits.append("motors running" if self.motors else "motors off")
        if not self.sampled:
            bits.append(f"too few samples to be a fall (< {MIN_FALL_SAMPLES})")
        return f"free fall {self.start:.3f}-{self.end:.3f} s ({self.duration:.3f} s): " + ", ".join(
            bits
        )


@dataclass(frozen=True, slots=True)
class Verdict:
    """What a log shows (:data:`KINDS`), how sure, and why (one line per piece of evidence)."""

    kind: str
    confidence: str  # "high", "medium", "low"
    evidence: tuple[str, ...] = ()
    falls: tuple[Fall, ...] = field(default_factory=tuple)

    @property
    def is_throw(self) -> bool:
        """True for a throw: only then are the controller's events a launch and a recovery."""
        return self.kind == "throw"

    def headline(self) -> str:
        """The first line of every summary and report."""
        why = "; ".join(self.evidence[:3]) or "no evidence either way"
        return f"verdict: {self.kind} ({self.confidence} confidence): {why}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "kind": self.kind,
            "confidence": self.confidence,
            "evidence": list(self.evidence),
            "falls": [
                {
                    "start": f.start,
                    "end": f.end,
                    "samples": f.samples,
                    "push": f.push,
                    "impact": f.impact,
                    "dv": f.dv,
                    "motors": f.motors,
                    "ballistic": f.ballistic,
                    "checked": f.checked,
                }
                for f in self.falls
            ],
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Verdict:
        """Inverse of :meth:`to_dict` (the falls' details are not kept)."""
        return cls(str(d["kind"]), str(d["confidence"]), tuple(d.get("evidence") or ()))


class _Clock:
    """Samples of a time column between two times: by binary search where the column is in
    order (a long log has thousands of falls; a mask over the whole log for each made the
    verdict of a 10 M-row log take 40 s), else by mask; the same samples either way."""

    def __init__(self, t: FloatArray) -> None:
        self.t = t
        self.ordered = bool(np.all(t[1:] >= t[:-1]))  # False with a NaN anywhere

    def between(
        self, x: npt.NDArray[Any], lo: float, hi: float, *, open_lo: bool, open_hi: bool
    ) -> npt.NDArray[Any]:
        """``x`` where ``lo <(=) t <(=) hi`` (``open_lo``: ``t > lo``; ``open_hi``: ``t < hi``)."""
        if self.ordered:
            i = np.searchsorted(self.t, lo, side="right" if open_lo else "left")
            j = np.searchsorted(self.t, hi, side="left" if open_hi else "right")
            return x[i : max(i, j)]
        t = self.t
        return x[((t > lo) if open_lo else (t >= lo)) & ((t < hi) if open_hi else (t <= hi))]


def _total(t: FloatArray, mask: npt.NDArray[np.bool_]) -> float:
    """Seconds for which ``mask`` holds (each sample counts until the next, gaps capped)."""
    if len(t) < 2:
        return 0.0
    dt = np.minimum(np.diff(t), 1.0)
    return float(np.sum(dt[mask[:-1]]))


class _Motors:
    """Motor outputs (normalised u_i) where the log has them."""

    def __init__(self, log: FlightLog) -> None:
        self.t: FloatArray | None = None
        self.on: npt.NDArray[np.bool_] | None = None
        self.clock: _Clock | None = None
        if "controller" not in log:
            return
        df = log["controller"]
        cols = [c for c in MOTOR_COMMANDS if c in df.columns]
        if not cols:
            return
        u = df[cols].to_numpy(dtype=np.float64)
        with np.errstate(all="ignore"):
            mean = np.nanmean(np.where(np.isfinite(u), u, np.nan), axis=1)
        self.t = column(df, "t")
        self.on = np.nan_to_num(mean, nan=0.0) > MOTOR_ON
        self.clock = _Clock(self.t)

    @property
    def known(self) -> bool:
        return self.t is not None

    def running(self, t0: float, t1: float) -> bool | None:
        """Motors on for most of ``[t0, t1]`` (None: not logged)."""
        if self.t is None or self.on is None or self.clock is None:
            return None
        sel = self.clock.between(self.on, t0, t1, open_lo=False, open_hi=False)
        if not len(sel):
            i = int(np.clip(np.searchsorted(self.t, t0, side="right") - 1, 0, len(self.t) - 1))
            return bool(self.on[i])
        return bool(np.mean(sel) > 0.5)

    def seconds_on(self) -> float:
        if self.t is None or self.on is None:
            return 0.0
        return _total(self.t, self.on)


def motor_state(log: FlightLog) -> _Motors:
    """The log's motor outputs: ``.running(t0, t1)`` (None where none are logged)."""
    return _Motors(log)


def find_falls(log: FlightLog) -> tuple[Fall, ...]:
    """Free falls in the IMU with their checks (see :class:`Fall` and the module docstring)."""
    if "imu" not in log or len(log["imu"]) < 2:
        return ()
    imu = log["imu"]
    t = column(imu, "t")
    a = row_norm(imu, ACC)
    a[~np.isfinite(a)] = G  # a damaged sample: neither a fall nor a push
    low = moving_mean(t, a, SMOOTH) < FALL_ACC
    edges = np.flatnonzero(np.diff(np.concatenate([[0], low.astype(np.int8), [0]])))
    motors = _Motors(log)
    zdot = None
    if "altitude" in log and "z_dot" in log["altitude"].columns:
        alt = log["altitude"]
        zt, zv = column(alt, "t"), column(alt, "z_dot")
        ok = np.isfinite(zv)
        if ok.sum() >= 2:
            zdot = (zt[ok], zv[ok])
    out = []
    clock = _Clock(t)
    for i0, i1 in zip(edges[::2], edges[1::2] - 1, strict=True):
        t0, t1 = float(t[i0]), float(t[i1])
        if t1 - t0 < MIN_FREE_FALL - 1e-9:
            continue
        pre = clock.between(a, t0 - PUSH_WINDOW, t0, open_lo=False, open_hi=True)
        post = clock.between(a, t1, t1 + IMPACT_WINDOW, open_lo=True, open_hi=False)
        push = float(pre.max()) if len(pre) and pre.max() > PUSH_ACC else None
        impact = float(post.max()) if len(post) and post.max() > IMPACT_ACC else None
        dv = None
        if zdot is not None and zdot[0][0] <= t0 and zdot[0][-1] >= t1:
            dv = float(np.interp(t1, *zdot) - np.interp(t0, *zdot))
        out.append(
            Fall(
                t0,
                t1,
                int(i1 - i0 + 1),
                push,
                impact,
                dv,
                motors.running(t0 + 0.02, t1),
                motors.running(t1, t1 + 1.0),
            )
        )
    return tuple(out)


def _log_words(log: FlightLog) -> tuple[list[str], list[str]]:
    """(throw evidence, flight evidence) from the log's modes, messages and EV records."""
    throw: list[str] = []
    flight: list[str] = []
    for e in log.events:
        if e.kind == "mode" and (e.text.upper() == "THROW" or THROW_WORDS.search(e.text)):
            throw.append(f"the log's mode THROW at {e.t:.3f} s")
        elif e.kind == "message" and THROW_WORDS.search(e.text):
            throw.append(f"the log's message {e.text!r} at {e.t:.3f} s")
        elif e.kind == "message" and FLIGHT_WORDS.search(e.text):
            flight.append(f"the log's message {e.text!r} at {e.t:.3f} s")
    order = ["NOT_LANDED", "ARMED", "AUTO_ARMED", "LAND_COMPLETE", "LAND_COMPLETE_MAYBE"]
    evs = [ev for ev in log.metadata.extra.get("ev") or [] if str(ev.get("name")) in FLIGHT_EV]
    for ev in sorted(evs, key=lambda ev: order.index(str(ev.get("name")))):
        flight.append(f"the log's EV {ev.get('name')} at {float(ev.get('t', 0.0)):.3f} s")
    flown = log.metadata.extra.get("provenance")
    if isinstance(flown, dict) and flown:
        throw.append("the log's provenance: a simulated throw flown closed loop")
    return throw, flight


def _arming(log: FlightLog) -> tuple[list[str], bool | None]:
    """PX4 ``vehicle_status`` arming (the importer's ``extra["arming"]``): evidence lines and
    whether the vehicle was ever armed (None: not logged)."""
    changes = log.metadata.extra.get("arming") or []
    if not changes:
        return [], None
    armed = [c for c in changes if c.get("armed")]
    if not armed:
        states = sorted({int(c["state"]) for c in changes})
        return [f"vehicle_status: never armed (arming_state {states})"], False
    return [f"vehicle_status: armed at {float(armed[0]['t']):.3f} s"], True


def _simulated(log: FlightLog) -> list[str]:
    """The log's own word that it comes from a software-in-the-loop simulator."""
    for e in log.events:
        if e.kind == "message" and "SITL" in e.text:
            return [f"the log's message {e.text!r}: a software-in-the-loop simulation"]
    return []


def _climb(log: FlightLog) -> tuple[float, float] | None:
    """(largest height above ground level [m], seconds above :data:`CLIMB`), or None."""
    if "altitude" not in log or len(log["altitude"]) < 2:
        return None
    alt = log["altitude"]
    t, z = column(alt, "t"), column(alt, "z")
    ok = np.isfinite(z)
    if ok.sum() < 2:
        return None
    t, z = t[ok], z[ok]
    ground = float(np.percentile(z, 5))
    h = z - ground
    return float(h.max()), _total(t, h > CLIMB)


def _imu_motion(log: FlightLog) -> tuple[float, float, float] | None:
    """(vibration RMS [m/s^2], seconds of hand-like body rates, share of still samples)."""
    if "imu" not in log or len(log["imu"]) < 10:
        return None
    imu = log["imu"]
    t = column(imu, "t")
    vib = _vibration(t, row_norm(imu, ACC))  # (its arrays freed before the gyro's)
    w = row_norm(imu, GYRO)
    w[~np.isfinite(w)] = 0.0  # a sample that is not finite (a damaged log) weighs as rest
    return vib, _total(t, w > HANDLING_RATE), float(np.mean(w < STILL_RATE))


def _vibration(t: FloatArray, a: FloatArray) -> float:
    """Median of the 1 s moving RMS of |a| minus its 0.1 s moving mean [m/s^2] (NaN when
    sampled below 50 Hz); ``a``, the samples' |a|, is overwritten."""
    a[~np.isfinite(a)] = G  # a damaged sample weighs as rest, not as an infinite shake
    if (len(t) - 1) / max(float(t[-1] - t[0]), 1e-9) < 50.0:
        return float("nan")
    hp = moving_mean(t, a, 0.1)  # in place: one temporary at a time on a long log
    np.subtract(a, hp, out=hp)
    del a
    win = moving_mean(t, np.multiply(hp, hp, out=hp), 1.0, out=hp)
    return float(np.median(np.sqrt(win, out=win), overwrite_input=True))


@dataclass(frozen=True, slots=True)
class _Facts:
    """Everything :func:`judge` weighs, found once."""

    said_throw: list[str]
    said_flight: list[str]
    falls: tuple[Fall, ...]
    motors: _Motors
    climb: tuple[float, float] | None
    motion: tuple[float, float, float] | None

    @property
    def good(self) -> list[Fall]:
        return [f for f in self.falls if f.checked]

    @property
    def provenance(self) -> bool:
        return any("provenance" in s for s in self.said_throw)

    @property
    def launched(self) -> list[Fall]:
        """Checked falls after a push that the motors caught (or the log says were throws)."""
        return [
            f
            for f in self.good
            if f.push is not None
            and (
                f.motors_after is True
                or self.provenance
                or (f.impact is None and f.motors_after is not False)
            )
        ]

    @property
    def flew(self) -> bool:
        return self.motors.seconds_on() >= MOTOR_HOLD

    @property
    def airborne(self) -> bool:
        return self.climb is not None and self.climb[1] >= CLIMB_HOLD

    @property
    def vibrating(self) -> bool:
        return (
            self.motion is not None
            and bool(np.isfinite(self.motion[0]))
            and (self.motion[0] > VIBRATION)
        )

    def signals(self) -> list[str]:
        """Evidence lines from the motor outputs, the altitude and the vibration."""
        ev = []
        if self.motors.known:
            ev.append(f"motor outputs running for {self.motors.seconds_on():.1f} s")
        if self.climb is not None:
            ev.append(
                f"altitude up to {self.climb[0]:.1f} m above its ground level, "
                f"{self.climb[1]:.1f} s above {CLIMB:g} m"
            )
        if self.vibrating and self.motion is not None:
            ev.append(f"rotor vibration in the IMU ({self.motion[0]:.1f} m/s^2 RMS)")
        return ev


def _powered(f: _Facts, ev: list[str]) -> Verdict | None:
    """Powered flight (the log's words, motors and climb) or a bench run, else None."""
    pushed = any(x.push is not None for x in f.good)
    unpowered_climb = f.airborne and not (f.motors.known or pushed)
    if f.said_flight or (f.airborne and (f.flew or f.vibrating)) or unpowered_climb:
        votes = sum([bool(f.said_flight), f.flew, f.airborne, f.vibrating])
        extra = [f"{len(f.falls)} low-g phase(s) under power, not throws"] if f.falls else []
        conf = "high" if votes >= 2 else "medium"
        return Verdict("powered flight", conf, tuple(f.said_flight[:3] + ev + extra), f.falls)
    if f.flew:
        ev = [*ev, "motors ran but the vehicle never climbed"]
        return Verdict("bench", "medium", tuple(ev), f.falls)
    return None


def _unpowered(f: _Facts, ev: list[str]) -> Verdict:
    """A log with no sign of power: a drop, handling, a still vehicle, or nothing."""
    if f.motion is None:
        if f.said_throw:
            return Verdict("throw", "low", tuple(f.said_throw), f.falls)
        why = ev or ["no IMU, no motor outputs, no mode or message to judge by"]
        return Verdict("none", "high" if f.climb is None else "low", tuple(why), f.falls)
    _vib, handled_s, still = f.motion
    handled = handled_s >= HANDLING_HOLD
    moved = f"body rates above {HANDLING_RATE:g} rad/s for {handled_s:.1f} s"
    dropped = [x for x in f.good if x.motors is not True]
    if dropped and handled:
        ev = [
            f"{moved} with the motors off or not logged and no climb",
            f"a drop or toss, caught: {dropped[0].text()}",
        ]
        return Verdict("handling", "medium", tuple(ev), f.falls)
    if dropped:
        return Verdict("drop", "medium", (dropped[0].text(),), f.falls)
    if handled:
        ev.append(f"{moved}, no climb, no free fall; still for {still * 100:.0f}% of the samples")
        return Verdict("handling", "medium", tuple(ev), f.falls)
    ev.append(f"IMU still ({still * 100:.0f}% of samples below {STILL_RATE:g} rad/s)")
    return Verdict("bench", "medium" if still > 0.9 else "low", tuple(ev), f.falls)


def judge(log: FlightLog) -> Verdict:
    """The verdict on ``log`` (see the module docstring for the order of the rules)."""
    said_throw, said_flight = _log_words(log)
    f = _Facts(said_throw, said_flight, find_falls(log), _Motors(log), _climb(log),
               _imu_motion(log))  # fmt: skip
    if any("mode THROW" in s or "message" in s for s in said_throw):
        ev = said_throw + [x.text() for x in f.good[:2]]
        return Verdict("throw", "high", tuple(ev), f.falls)
    launched = f.launched
    if launched and not (said_flight and not said_throw):
        ev = [*said_throw, launched[0].text()]
        if len(launched) > 1:
            ev.append(f"{len(launched) - 1} more such fall(s)")
        return Verdict("throw", "high" if said_throw else "medium", tuple(ev), f.falls)
    arming, ever_armed = _arming(log)
    ev = _simulated(log) + arming + f.signals()
    verdict = _powered(f, ev) or _unpowered(f, ev)
    if ever_armed is False and verdict.kind in ("handling", "bench", "drop"):
        verdict = replace(verdict, confidence="high")  # its own word: never armed
    return verdict


ON_GROUND_WORDS = re.compile(r"takeoff detected|throttle armed", re.IGNORECASE)


def on_ground_until(log: FlightLog) -> float | None:
    """[s] Until when the log says the vehicle was on the ground: its first arming (ArduPilot
    ``EV ARMED``) or take-off message, if that comes after the log starts; else None."""
    times = [
        float(ev.get("t", 0.0))
        for ev in log.metadata.extra.get("ev") or []
        if ev.get("name") == "ARMED"
    ]
    times += [e.t for e in log.events if e.kind == "message" and ON_GROUND_WORDS.search(e.text)]
    first = min(times, default=None)
    return first if first is not None and first > 0.0 else None


def log_verdict(trace: Any) -> Verdict | None:
    """The verdict a replay recorded in a Trace's metadata (None: not recorded)."""
    d = getattr(trace, "metadata", {}).get("verdict")
    return Verdict.from_dict(d) if isinstance(d, dict) else None
