"""Event marks: the one description of every event a report shows, for every output.

An :class:`EventMark` is an event's time, letter, colour, meaning, run, kind and
own label.  :func:`event_marks` makes them for a run: the controller's events
(launches, free-fall starts, recoveries, resets, anomalies), what the ground did
when a source knows (crash, soft contact, landing) and the log's own events
(flight-mode changes, messages from :attr:`flightlog.log.types.FlightLog.events`).
:data:`EVENT_KINDS` holds the letter, colour and meaning of each kind.

The matplotlib figures draw them (:func:`flightlog.report.style.draw_events`);
any other output (an interactive page, a rerun recording) should take its event
times, labels and colours from here too, so that every view agrees.  No
plotting library is imported.  Letters follow the paper's Fig. 16 (a: tossing
detected, b: free fall detected, c: recovery achieved), extended with d (crash),
g (soft ground contact), l (landed), r (reset) and ! (anomaly); run B's carry a
prime (a′).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from controller import Trace
from flightlog.log.types import LogEvent
from flightlog.log.verdict import log_verdict

SIGNAL_COLOURS = {
    "gamma_mu": "#9467bd",
    "gamma_a": "#ff7f0e",
    "gamma_R": "#17becf",
}
"""Colours of the switching terms whose events are lettered a, b, c (as in the figures)."""

RUN_PRIMES = ("", "′")
"""Event letters carry a prime for run B (a, b, c / a′, b′, c′)."""


@dataclass(frozen=True, slots=True)
class EventMark:
    """One event line: the single description of an event that every output draws from.

    Attributes
    ----------
    t : time [s] on the run's clock.
    letter : the letter drawn above the axes (``a``, ``b′``, ``d``, ``!``); for a log
        event, ``""`` (its ``label`` is drawn instead).
    colour : line and letter colour.
    meaning : the legend text of its kind (``"d: crash (...)"``).
    run : index of the run it belongs to (0: A, 1: B).
    kind : one of :data:`EVENT_KINDS`.
    label : this event's own text (the mode name, the message, the impact speed,
        the anomaly), for tooltips and lists.
    """

    t: float
    letter: str
    colour: str
    meaning: str
    run: int
    kind: str = ""
    label: str = ""


EVENT_KINDS: dict[str, tuple[str, str, str]] = {
    # kind: (letter, colour, meaning)
    "launch": ("a", SIGNAL_COLOURS["gamma_mu"], "a: tossing detected (γ_μ ≥ 0.5)"),
    "free_fall": ("b", SIGNAL_COLOURS["gamma_a"], "b: free fall detected (γ_a < 0.5)"),
    "recovery": ("c", SIGNAL_COLOURS["gamma_R"], "c: recovery achieved (γ_R ≥ 0.5)"),
    "crash": ("d", "#b2182b", "d: CRASH"),
    "contact": ("g", "#8c6d31", "g: soft ground contact"),
    "landing": ("l", "#4d4d4d", "l: landed"),
    "reset": ("r", "#7b3294", "r: controller reset"),
    "anomaly": ("!", "#e6550d", "!: anomaly (see Events)"),
    "mode": ("", "#525252", "flight-mode change (log)"),
    "message": ("", "#969696", "message (log)"),
}
"""Letter, colour and legend meaning of every kind of event mark (the paper's a/b/c first)."""


NOT_A_THROW_MEANINGS = {
    "launch": "a: launch the controller would detect (γ_μ ≥ 0.5; not a throw)",
    "free_fall": "b: low g (γ_a < 0.5; not a throw's free fall)",
    "recovery": "c: handover (γ_R ≥ 0.5; not a recovery)",
}
"""The paper's a/b/c as the legend says them for a log that is not a throw."""


def event_meaning(kind: str, trace: Trace) -> str:
    """What a controller event of ``kind`` (launch, free_fall, recovery, ...) means under the
    log's verdict: the paper's words for a throw, :data:`NOT_A_THROW_MEANINGS` otherwise."""
    verdict = log_verdict(trace)
    if verdict is not None and not verdict.is_throw and kind in NOT_A_THROW_MEANINGS:
        return NOT_A_THROW_MEANINGS[kind]
    return EVENT_KINDS[kind][2]


def _mark(kind: str, t: float, run: int, label: str = "", meaning: str = "") -> EventMark:
    letter, colour, default = EVENT_KINDS[kind]
    meaning = meaning or default
    return EventMark(t, letter + RUN_PRIMES[run] if letter else "", colour, meaning, run, kind,
                     label)  # fmt: skip


def _ground_marks(trace: Trace, run: int) -> list[EventMark]:
    g = trace.events.ground
    if g is None:
        return []
    marks = []
    t_crash = g.t_crash if g.t_crash is not None else g.t_contact
    if g.crashed and t_crash is not None:
        speed = g.impact_speed if t_crash == g.t_contact else None
        at = f", impact {speed:.2f} m/s" if speed is not None else ""
        marks.append(_mark("crash", t_crash, run, f"crash at {t_crash:.3f} s{at}"))
    known = {t_crash if g.crashed else None, g.t_landed if g.landed else None}
    if g.t_contact is not None and g.t_contact not in known:
        text = f"soft ground contact at {g.t_contact:.3f} s, {_speed(g.impact_speed)}"
        marks.append(_mark("contact", g.t_contact, run, text))
    if g.landed and g.t_landed is not None:
        marks.append(_mark("landing", g.t_landed, run, f"landed at {g.t_landed:.3f} s"))
    return marks


def _speed(v: float | None) -> str:
    return "unknown speed" if v is None else f"{v:.2f} m/s"


def event_marks(trace: Trace, run: int = 0, log_events: Sequence[LogEvent] = ()) -> list[EventMark]:
    """Every event mark of a run, in time order.

    The controller's events (launches, free-fall starts, recoveries, resets,
    anomalies), what the ground did when it is known (crash, soft contact,
    landing) and the log's own events (mode changes, messages).
    """
    ev = trace.events
    verdict = log_verdict(trace)
    thrown = verdict is None or verdict.is_throw
    say = {} if thrown else NOT_A_THROW_MEANINGS
    marks = [
        _mark("launch", t, run, f"launch at {t:.3f} s", say.get("launch", "")) for t in ev.launches
    ]
    marks += [
        _mark("free_fall", a, run, f"free fall {a:.3f}-{b:.3f} s", say.get("free_fall", ""))
        for a, b in ev.free_falls
    ]
    done = (
        "recovered"
        if thrown or verdict is None
        else (f"handover (not a recovery: the log is a {verdict.kind})")
    )
    marks += [
        _mark("recovery", t, run, f"{done} at {t:.3f} s", say.get("recovery", ""))
        for t in ev.recoveries
    ]
    marks += [_mark("reset", t, run, f"reset at {t:.3f} s") for t in ev.resets]
    marks += _ground_marks(trace, run)
    marks += [_mark("anomaly", a.t, run, f"{a.kind}: {a.text}") for a in ev.anomalies]
    marks += [_mark(e.kind if e.kind in ("mode", "message") else "message", e.t, run, e.text)
              for e in log_events]  # fmt: skip
    return sorted(marks, key=lambda m: m.t)
