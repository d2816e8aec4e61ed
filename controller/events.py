"""Events of a controller run: what happened, when, and what did not make sense.

:class:`Events` is found in a Trace's switch signals (SPEC section 2) by
:meth:`Events.detect`, with the definitions that make it read right on real
logs as well as on simulated throws:

* a **launch** is gamma_mu rising through 0.5;
* a **free fall** is a run of ticks with gamma_a < 0.5 lasting at least
  :data:`MIN_FREE_FALL` (first to last low tick).  Shorter dips (one low sample
  at an impact, a catch, a vibration peak) are only counted (``brief_dips``);
* a **recovery** is gamma_R rising through 0.5 *after a launch of the same
  deployment*; gamma_R reaching 0.5 before any launch is an anomaly;
* a **reset** is gamma_mu falling through 0.5: the controller cleared its
  integrals after a landing (section VI) and waits for a new deployment.

What the ground did (contact, impact speed, crash, landing) is not in the
switch signals: a closed-loop simulation or a simulated log's truth stream
supplies it as a :class:`GroundContact`; a real log has none, and the
summary says so.  :class:`Anomaly` entries are the detections a user should
not take at face value (handling taken for a launch, a handover before any
launch, a drop that starts after the handover, a fall with the motors off).
Times in seconds on the Trace's clock.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

MIN_FREE_FALL = 0.1
"""[s] Shortest free fall taken as an event: gamma_a below 0.5 from its first to its last
low tick for at least this long.  A thrown vehicle falls for tenths of a second (the
paper: 0.8 s); a single low sample at an impact or a catch lasts 0 s, and the 3-sample
dips of an oscillating airframe (ansfl, 120 Hz) 17 ms.  The signal gamma_a is kept as it is."""

HANDLING_WINDOW = 3.0
"""[s] A launch with no free fall starting within this long after it is reported as
handling (a knock, a shake, a carried vehicle), not a throw."""

LEVEL = 0.5
"""Every switch event is a crossing of this level (SPEC section 2)."""

TIME_TOL = 1e-9
"""[s] Durations are compared with this slack (tick times are rounded to nanoseconds)."""


def rising(t: FloatArray, x: FloatArray, level: float = LEVEL) -> list[float]:
    """Times where ``x`` first reaches ``level`` after being below it (or starts there)."""
    above = x >= level
    idx = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    if len(above) and above[0]:
        idx = np.concatenate([[0], idx])
    return [float(t[i]) for i in idx]


def falling(t: FloatArray, x: FloatArray, level: float = LEVEL) -> list[float]:
    """Times of the first tick below ``level`` after a tick at or above it."""
    above = x >= level
    idx = np.flatnonzero(~above[1:] & above[:-1]) + 1
    return [float(t[i]) for i in idx]


def intervals_below(t: FloatArray, x: FloatArray, level: float = LEVEL) -> list[tuple[int, int]]:
    """``(first, last)`` tick index of every run of ticks with ``x < level``."""
    below = x < level
    if not below.any():
        return []
    edges = np.diff(below.astype(np.int8))
    starts = [int(i) for i in np.flatnonzero(edges == 1) + 1]
    ends = [int(i) for i in np.flatnonzero(edges == -1)]
    if below[0]:
        starts.insert(0, 0)
    if below[-1]:
        ends.append(len(x) - 1)
    return list(zip(starts, ends, strict=True))


def _fmt(x: float | None, unit: str = "s", digits: int = 3) -> str:
    return "none" if x is None else f"{x:.{digits}f} {unit}"


@dataclass(frozen=True, slots=True)
class GroundContact:
    """What the ground did to the vehicle, from a source that knows (never guessed).

    Attributes
    ----------
    source : where it comes from: ``"plant"`` (a closed-loop simulation) or
        ``"truth stream"`` (the plant's state recorded in a simulated log).
    t_release : the hand let go [s] (None: not known).
    t_contact : first ground contact after the release [s] (None: none).
    impact_speed : speed at that contact [m/s].
    crashed, t_crash : hit the ground too fast or too tilted, and when [s].
    landed, t_landed : touched down softly after the recovery (the pilot's landing) [s].
    """

    source: str
    t_release: float | None = None
    t_contact: float | None = None
    impact_speed: float | None = None
    crashed: bool = False
    t_crash: float | None = None
    landed: bool = False
    t_landed: float | None = None

    @property
    def origin(self) -> str:
        """Whose flight this is, in words: the simulated plant's, or the logged flight's."""
        if self.source == "truth stream":
            return "the logged flight, from the log's truth stream"
        return f"from the {self.source}"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (the keys of the dataclass)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GroundContact:
        """Inverse of :meth:`to_dict` (unknown keys ignored)."""
        known = {k: d[k] for k in cls.__dataclass_fields__ if k in d}
        return cls(**known)


@dataclass(frozen=True, slots=True)
class Anomaly:
    """A detection not to take at face value: time [s], kind, and a sentence for people."""

    t: float
    kind: str
    text: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"t": self.t, "kind": self.kind, "text": self.text}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Anomaly:
        """Inverse of :meth:`to_dict`."""
        return cls(float(d["t"]), str(d["kind"]), str(d["text"]))


OUTCOME_FIELDS = ("crashed", "t_contact", "impact_speed", "landed", "t_landed", "resets")
"""The outcome fields every output carries under these names (replay ``--json``, batch
summaries, compare, the report), as :class:`sim.outcome.Outcome` names them."""


@dataclass(frozen=True, slots=True)
class Events:
    """Events of a controller run (see the module docstring); times in seconds.

    Attributes
    ----------
    launches : gamma_mu rising through 0.5.
    free_falls : ``(start, end)`` of every free fall of at least :data:`MIN_FREE_FALL`.
    recoveries : gamma_R rising through 0.5 after a launch of the same deployment.
    resets : gamma_mu falling through 0.5 (the controller reset after a landing).
    brief_dips : gamma_a < 0.5 runs shorter than :data:`MIN_FREE_FALL` (not events).
    anomalies : detections not to take at face value, in time order.
    ground : what the ground did, when a source knows (None: not known).
    """

    launches: tuple[float, ...] = ()
    free_falls: tuple[tuple[float, float], ...] = ()
    recoveries: tuple[float, ...] = ()
    resets: tuple[float, ...] = ()
    brief_dips: int = 0
    anomalies: tuple[Anomaly, ...] = ()
    ground: GroundContact | None = None

    @property
    def t_launch(self) -> float | None:
        """First launch [s], or None."""
        return self.launches[0] if self.launches else None

    @property
    def t_recovered(self) -> float | None:
        """First recovery [s], or None."""
        return self.recoveries[0] if self.recoveries else None

    @property
    def crashed(self) -> bool:
        """True when a source that knows says the vehicle crashed."""
        return self.ground is not None and self.ground.crashed

    @classmethod
    def detect(
        cls,
        t: FloatArray,
        gamma_mu: FloatArray,
        gamma_a: FloatArray,
        gamma_R: FloatArray,
        ground: GroundContact | None = None,
        acc_norm: FloatArray | None = None,
        alpha_mu: float | None = None,
        gated: bool | None = None,
    ) -> Events:
        """Find the events in the switch signals (``(N,)`` each, on the ticks ``t`` [s]).

        ``acc_norm`` [m/s^2] and the launch threshold ``alpha_mu`` [m/s^2], when
        given, let an anomaly name the acceleration peak that caused it; ``gated``
        (the variant gates gamma_R on a free fall having been seen; None: not known)
        keeps an anomaly from claiming what gamma_R can do.
        """
        runs = intervals_below(t, gamma_a)
        long = [(a, b) for a, b in runs if t[b] - t[a] >= MIN_FREE_FALL - TIME_TOL]
        falls = [(float(t[a]), float(t[b])) for a, b in long]
        launches = rising(t, gamma_mu)
        resets = falling(t, gamma_mu)
        handovers = rising(t, gamma_R)
        recoveries, early = _split_recoveries(handovers, launches, resets)
        anomalies = [
            *(_early_handover(tr, t, gamma_mu) for tr in early),
            *_handling(t, (acc_norm, alpha_mu), launches, falls, resets, gated),
            *_falls_out_of_turn(t, long, gamma_mu, gamma_R, launches, handovers),
        ]
        return cls(
            launches=tuple(launches),
            free_falls=tuple(falls),
            recoveries=tuple(recoveries),
            resets=tuple(resets),
            brief_dips=len(runs) - len(long),
            anomalies=tuple(sorted(anomalies, key=lambda a: a.t)),
        ).with_ground(ground)

    def with_ground(self, ground: GroundContact | None) -> Events:
        """The same events with ``ground`` as what the ground did.

        A handover after a crash is not a recovery: a vehicle lying still on the
        ground is level and slow, so (40) integrates; it becomes an anomaly.
        """
        rec = self.recoveries
        if ground is None or not ground.crashed:
            return replace(self, ground=ground)
        t_crash = ground.t_crash if ground.t_crash is not None else ground.t_contact
        if t_crash is None:
            return replace(self, ground=ground)
        late = tuple(t for t in rec if t > t_crash)
        after = tuple(
            Anomaly(
                t,
                "handover after crash",
                f"gamma_R reached 0.5 {t - t_crash:.2f} s after the crash at {t_crash:.3f} s, "
                "while the vehicle lay still on the ground: not a recovery",
            )
            for t in late
        )
        kept = replace(self, recoveries=tuple(t for t in rec if t <= t_crash), ground=ground)
        return kept.with_anomalies(after)

    def with_anomalies(self, extra: tuple[Anomaly, ...]) -> Events:
        """The same events with ``extra`` anomalies merged in, in time order."""
        return replace(self, anomalies=tuple(sorted((*self.anomalies, *extra), key=lambda a: a.t)))

    def outcome(self) -> dict[str, Any]:
        """:data:`OUTCOME_FIELDS` (None where no source knows), plus ``ground_source``."""
        g = self.ground
        out: dict[str, Any] = {k: None for k in OUTCOME_FIELDS}
        out["resets"] = len(self.resets)
        out["ground_source"] = None if g is None else g.source
        if g is not None:
            out.update(
                crashed=g.crashed,
                t_contact=g.t_contact,
                impact_speed=g.impact_speed,
                landed=g.landed,
                t_landed=g.t_landed,
            )
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form."""
        return {
            "t_launch": self.t_launch,
            "t_recovered": self.t_recovered,
            "launches": list(self.launches),
            "free_falls": [list(iv) for iv in self.free_falls],
            "min_free_fall_s": MIN_FREE_FALL,
            "brief_dips": self.brief_dips,
            "recoveries": list(self.recoveries),
            "resets": list(self.resets),
            "ground": None if self.ground is None else self.ground.to_dict(),
            "anomalies": [a.to_dict() for a in self.anomalies],
        }

    def headline(self) -> str | None:
        """The crash, as the first line of every summary; None when there was none."""
        g = self.ground
        if g is None or not g.crashed:
            return None
        t = g.t_crash if g.t_crash is not None else g.t_contact
        speed = g.impact_speed if t == g.t_contact else None
        rec = self.t_recovered
        when = (
            "before any recovery"
            if rec is None or (t is not None and rec > t)
            else (f"after the recovery at {rec:.3f} s")
        )
        at = f", impact {speed:.2f} m/s" if speed is not None else ""
        return f"CRASHED at {_fmt(t)}{at}, {when} ({g.origin})"

    def summary(self, thrown: bool = True) -> str:
        """Human lines: crash first, then launch, free falls, recovery, ground, anomalies.

        ``thrown`` False (the log is not a throw: a powered flight, handling, a bench
        test) words the switch events as what the controller *would have* detected:
        a launch, a free fall and a handover, never a recovery.
        """
        head = self.headline()
        lines = [head] if head is not None else []
        if not thrown:
            return "\n".join([*lines, *self._would_have()])
        lines.append(f"launch (gamma_mu >= 0.5):   {', '.join(map(_fmt, self.launches)) or 'none'}")
        dips = (
            f" ({self.brief_dips} dip(s) shorter than {MIN_FREE_FALL:g} s not counted)"
            if self.brief_dips
            else ""
        )
        if self.free_falls:
            shown = [f"{a:.3f}-{b:.3f} s ({b - a:.3f} s)" for a, b in self.free_falls[:6]]
            more = len(self.free_falls) - len(shown)
            lines.append(
                "free fall (gamma_a < 0.5):  "
                + ", ".join(shown)
                + (f", and {more} more" if more > 0 else "")
                + dips
            )
        else:
            lines.append(f"free fall (gamma_a < 0.5):  none{dips}")
        lines.append(
            f"recovered (gamma_R >= 0.5): {', '.join(map(_fmt, self.recoveries)) or 'none'}"
        )
        lines += self._ground_lines()
        if self.resets:
            # gamma_mu falling: the controller judged itself landed (its altimeter), which
            # may come before the true touchdown the ground line dates
            lines.append(f"controller reset (gamma_mu < 0.5, it judged itself landed): "
                         f"{', '.join(map(_fmt, self.resets))}")  # fmt: skip
        if self.anomalies:
            lines.append("anomalies:")
            lines += [f"  {a.t:8.3f} s  {a.kind}: {a.text}" for a in self.anomalies]
        return "\n".join(lines)

    def _would_have(self) -> list[str]:
        """The switch events of a log that is not a throw, as what the controller would do."""
        falls = ", ".join(f"{a:.3f}-{b:.3f} s" for a, b in self.free_falls[:6]) or "none"
        if len(self.free_falls) > 6:
            falls += f", and {len(self.free_falls) - 6} more"
        launches = ", ".join(map(_fmt, self.launches)) or "never"
        handovers = ", ".join(map(_fmt, self.recoveries)) or "never"
        lines = [
            "the controller, fed this log (not a throw), would have:",
            f"  detected launch (gamma_mu >= 0.5): {launches}",
            f"  seen free fall (gamma_a < 0.5):    {falls}",
            f"  handed over (gamma_R >= 0.5):      {handovers}"
            + (" (a handover, not a recovery)" if self.recoveries else ""),
            *self._ground_lines(),
        ]
        if self.anomalies:
            lines.append("anomalies:")
            lines += [f"  {a.t:8.3f} s  {a.kind}: {a.text}" for a in self.anomalies]
        return lines

    def _ground_lines(self) -> list[str]:
        g = self.ground
        if g is None:
            return ["ground contact:             unknown (no record of the vehicle's true state)"]
        if g.t_contact is None:
            contact = "none"
        else:
            kind = (
                "crash"
                if g.crashed and g.t_crash == g.t_contact
                else "landing"
                if g.landed and g.t_landed == g.t_contact
                else "soft"
            )
            contact = f"{g.t_contact:.3f} s at {_fmt(g.impact_speed, 'm/s', 2)} ({kind})"
        lines = [f"ground contact:             {contact} ({g.origin})"]
        if g.crashed and g.t_crash != g.t_contact:
            lines.append(f"crash:                      {_fmt(g.t_crash)}")
        lines.append(f"landed:                     {_fmt(g.t_landed) if g.landed else 'no'}")
        return lines


def _split_recoveries(
    handovers: list[float], launches: list[float], resets: list[float]
) -> tuple[list[float], list[float]]:
    """Handovers after a launch of the same deployment (recoveries), and the others."""
    good: list[float] = []
    early: list[float] = []
    for t in handovers:
        last_launch = max((x for x in launches if x <= t), default=None)
        last_reset = max((x for x in resets if x <= t), default=None)
        ok = last_launch is not None and (last_reset is None or last_reset <= last_launch)
        (good if ok else early).append(t)
    return good, early


def _value_at(t: FloatArray, x: FloatArray, at: float) -> float:
    i = int(np.searchsorted(t, at, side="right")) - 1
    return float(x[max(i, 0)])


def _early_handover(at: float, t: FloatArray, gamma_mu: FloatArray) -> Anomaly:
    g_mu = _value_at(t, gamma_mu, at)
    return Anomaly(
        at,
        "handover before launch",
        f"gamma_R reached 0.5 before any launch (gamma_mu = {g_mu:.2f}, raised part way by "
        "knocks or handling; (40) integrates gamma_mu gamma_theta gamma_Omega whenever the "
        "vehicle is level and slow): not a recovery",
    )


def _peak(t: FloatArray, acc: tuple[FloatArray | None, float | None], t0: float, t1: float) -> str:
    """``" (|a| above alpha_mu for N samples, peak X m/s^2 at T s)"`` within ``[t0, t1]``."""
    acc_norm, alpha_mu = acc
    if acc_norm is None:
        return ""
    sel = np.flatnonzero((t >= t0) & (t <= t1) & np.isfinite(acc_norm))
    if not len(sel):
        return ""
    i = sel[int(np.argmax(acc_norm[sel]))]
    above = ""
    if alpha_mu is not None:
        n = int(np.count_nonzero(acc_norm[sel] > alpha_mu))
        above = f"|a| above alpha_mu = {alpha_mu:.1f} m/s^2 in {n} sample(s), "
    return f" ({above}peak {acc_norm[i]:.1f} m/s^2 at {t[i]:.3f} s)"


def _handling(
    t: FloatArray,
    acc: tuple[FloatArray | None, float | None],
    launches: list[float],
    falls: list[tuple[float, float]],
    resets: list[float],
    gated: bool | None = None,
) -> list[Anomaly]:
    out = []
    handover = (
        "gamma_R cannot hand over until a free fall has been seen (gated variant)"
        if gated
        else "gamma_R can hand over without a fall (ungated variant)"
        if gated is False
        else "whether gamma_R can hand over without a fall depends on the variant's gate"
    )
    t_end = float(t[-1]) if len(t) else 0.0
    for t_l in launches:
        nxt = next((a for a, _ in falls if a >= t_l), None)
        if nxt is not None and nxt - t_l <= HANDLING_WINDOW:
            continue
        reset = next((r for r in resets if r > t_l), None)
        if reset is not None and reset - t_l <= HANDLING_WINDOW:
            continue  # a deployment that ended (landed) quickly: not handling
        window = min(HANDLING_WINDOW, t_end - t_l)
        later = f"; next free fall at {nxt:.3f} s" if nxt is not None else ""
        out.append(
            Anomaly(
                t_l,
                "launch without a throw",
                f"gamma_mu reached 0.5{_peak(t, acc, t_l - 0.5, t_l + 0.1)} with no free fall "
                f"(>= {MIN_FREE_FALL:g} s) within {window:.2f} s: not a throw; "
                f"gamma_mu stays latched (motors on) and {handover}{later}",
            )
        )
    return out


def _falls_out_of_turn(
    t: FloatArray,
    falls: list[tuple[int, int]],
    gamma_mu: FloatArray,
    gamma_R: FloatArray,
    launches: list[float],
    handovers: list[float],
) -> list[Anomaly]:
    """Free falls that start after the handover, or with the motors off."""
    out = []
    for a, b in falls:
        t_a, dur = float(t[a]), float(t[b] - t[a])
        g_r, g_mu = float(gamma_R[a]), float(gamma_mu[a])
        if g_r >= LEVEL:
            t_h = [h for h in handovers if h <= t_a]
            since = f" at {t_h[-1]:.3f} s" if t_h else ""
            launch = max((x for x in launches if x <= t_a), default=None)
            after = ""
            if launch is not None:
                order = "after" if t_h and t_h[-1] >= launch else "before"
                after = f", {order} the launch at {launch:.3f} s"
            out.append(
                Anomaly(
                    t_a,
                    "fall after handover",
                    f"a {dur:.2f} s free fall with gamma_R = {g_r:.2f} already (handed over"
                    f"{since}{after}): the controller tracks the pilot's q_j and runs no "
                    "recovery in this drop",
                )
            )
        elif g_mu < LEVEL:
            before = any(x <= t_a for x in launches)
            why = "after a reset" if before else "with no launch before it"
            out.append(
                Anomaly(
                    t_a,
                    "fall with motors off",
                    f"a {dur:.2f} s free fall {why} (gamma_mu = {g_mu:.2f}): a drop without "
                    "a push, the motors stay off",
                )
            )
    return out
