"""What a run came to, in the same fields everywhere: replay ``--json``, batch rows, compare.

Where the ground's side of the story comes from:

* a closed-loop run: the plant (:meth:`sim.outcome.Outcome.ground`, already in
  the Trace);
* an open-loop replay of a simulated log: its ``truth`` stream, whose per-tick
  phase says when the vehicle touched the ground, crashed or landed
  (:func:`ground_from_truth`);
* a real log: nothing.  An IMU cannot tell a catch from an impact, so contact,
  crash and landing stay unknown (None) and :func:`run_outcome` says so
  (``ground_source`` None, ``category`` None).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from controller import COLUMN_UNITS, GroundContact, Trace
from controller.events import OUTCOME_FIELDS
from flightlog.log.types import FlightLog
from flightlog.log.verdict import CLIMB
from sim.outcome import classify, ground_from_phase

__all__ = ["OUTCOME_FIELDS", "command_differences", "ground_from_truth", "run_outcome"]

UNKNOWN_GROUND = (
    "no record of the vehicle's true state (a real log: an IMU cannot tell a catch from a "
    "ground impact), so contact, crash and landing are unknown"
)
"""What the outputs say when no source knows what the ground did."""


OPEN_LOOP_OUTCOME = (
    "the recorded flight's: an open-loop replay feeds the controller the logged sensors, it "
    "does not fly the vehicle; --closed-loop asks what this controller would have done"
)
"""Whose outcome an open-loop replay shows (every summary says it)."""


def ground_from_truth(log: FlightLog, t_recovered: float | None) -> GroundContact | None:
    """Contact, impact, crash and landing from the log's ``truth`` stream (None without one)."""
    if "truth" not in log:
        return None
    truth = log["truth"]
    need = ("t", "phase", "z", "vx", "vy", "vz")
    if any(c not in truth.columns for c in need) or len(truth) < 2:
        return None
    t, phase, z = (truth[c].to_numpy(dtype=np.float64) for c in ("t", "phase", "z"))
    v = truth[["vx", "vy", "vz"]].to_numpy(dtype=np.float64)
    return ground_from_phase(t, phase, z, v, t_recovered)


CRASH_SPEED = 2.0
"""[m/s] A contact faster than this is a crash (the plant's default ``crash_speed``,
:class:`plant.scenario.Ground`)."""
CONTACT_HEIGHT = 0.2
"""[m] The logged altitude within this of its on-ground level is the ground."""


def ground_from_altitude(log: FlightLog, on_ground: float | None) -> GroundContact | None:
    """First ground contact after a flight, from the log's own altitude (None: not known).

    Only where the log says when the vehicle was still on the ground (an ArduPilot
    ``EV ARMED``, a PX4 "Takeoff detected": ``on_ground`` [s]): the
    altitude before that is the ground level; the contact is the first return to
    within :data:`CONTACT_HEIGHT` of it after a climb of ``flightlog.log.verdict.CLIMB``;
    the impact speed is the largest descent rate (``-z_dot``) in the 0.5 s around it.
    A log that starts in the air (ansfl) gets None: its zero is not the ground.
    """
    if on_ground is None or "altitude" not in log or "z_dot" not in log["altitude"]:
        return None
    alt = log["altitude"]
    t, z, v = (alt[c].to_numpy(dtype=np.float64) for c in ("t", "z", "z_dot"))
    before = np.isfinite(z) & (t <= on_ground)
    if before.sum() < 2:
        return None
    ground = float(np.median(z[before]))
    up = np.flatnonzero((t > on_ground) & (z > ground + CLIMB))
    if not len(up):
        return None
    down = np.flatnonzero((t > t[up[0]]) & (z <= ground + CONTACT_HEIGHT))
    if not len(down):
        return None
    t_c = float(t[down[0]])
    near = (t >= t_c - 0.25) & (t <= t_c + 0.25) & np.isfinite(v)
    speed = float(max(0.0, -np.min(v[near]))) if near.any() else None
    crashed = speed is not None and speed > CRASH_SPEED
    return GroundContact(
        source=f"log's altitude ({log.metadata.topic_map.get('altitude', 'altitude')})",
        t_contact=t_c,
        impact_speed=speed,
        crashed=crashed,
        t_crash=t_c if crashed else None,
        landed=not crashed and speed is not None,
        t_landed=t_c if not crashed and speed is not None else None,
    )


def run_outcome(trace: Trace) -> dict[str, Any]:
    """The outcome of ``trace``: :data:`OUTCOME_FIELDS`, ``recovered``, ``category``, source.

    ``recovered`` is a recovery before any crash, and only of a throw: for a log whose
    verdict (``metadata["verdict"]``, :mod:`flightlog.log.verdict`) is not a throw it is
    False, and the handover time goes to ``t_handover``; ``category`` is the
    :data:`sim.outcome.CATEGORIES` entry when the ground's side is known
    (:func:`sim.outcome.classify`, the sweep's definition), else None;
    ``ground_source`` says where the ground's side comes from and
    ``ground_origin`` says it in words.  For an open-loop replay of a simulated
    log, the ground's side is the *logged* flight's (what the controller that
    flew it did), not something the replay could change.
    """
    ev = trace.events
    out = ev.outcome()
    g = ev.ground
    t_rec = ev.t_recovered
    t_crash = None if g is None or not g.crashed else (g.t_crash or g.t_contact)
    recovered = t_rec is not None and (t_crash is None or t_rec <= t_crash)
    diverged = bool(trace.metadata.get("diverged", False))
    verdict = trace.metadata.get("verdict")
    kind = verdict.get("kind") if isinstance(verdict, dict) else None
    if kind is not None and kind != "throw":
        # not a throw (flightlog.log.verdict): a handover is not a recovery
        out["t_handover"] = t_rec
        recovered, t_rec = False, None
    out["verdict"] = kind
    out["recovered"] = recovered
    out["t_recovered"] = t_rec if recovered else None
    out["category"] = (
        None if g is None else classify(recovered, g.crashed, diverged, ev.t_launch is not None)
    )
    out["ground_origin"] = UNKNOWN_GROUND if g is None else g.origin
    return out


COMMANDS = ("F", "tau_x", "tau_y", "tau_z", "omega_1", "omega_2", "omega_3", "omega_4")
"""The controller outputs whose difference an open-loop compare prints."""


def command_differences(a: Trace, b: Trace) -> list[str]:
    """What differs between two controllers fed the same log: the largest |a - b| per command."""
    if len(a) != len(b) or not np.array_equal(a.time, b.time):
        return ["commands: the two runs tick on different clocks; not compared sample by sample"]
    parts = []
    for name in COMMANDS:
        d = np.abs(a[name] - b[name])
        if np.isfinite(d).any():
            i = int(np.nanargmax(d))
            parts.append(f"{name} {d[i]:.3g} {COLUMN_UNITS.get(name, '')} at {a.time[i]:.3f} s")
    return ["what the controllers command differently (largest |a - b|): " + "; ".join(parts)]
