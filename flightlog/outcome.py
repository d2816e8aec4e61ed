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
from flightlog.types import FlightLog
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


def run_outcome(trace: Trace) -> dict[str, Any]:
    """The outcome of ``trace``: :data:`OUTCOME_FIELDS`, ``recovered``, ``category``, source.

    ``recovered`` is a recovery before any crash, and only of a throw: for a log whose
    verdict (``metadata["verdict"]``, :mod:`flightlog.verdict`) is not a throw it is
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
        # not a throw (flightlog.verdict): a handover is not a recovery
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
