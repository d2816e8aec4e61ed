"""The paper's two experiments against a run: the "paper vs this run" table.

Section VII of Abaunza & Castillo states what its two AR.Drone throws did, in
the text and the captions of Figs. 5-23.  :data:`CLAIMS` writes each statement
down once, with where it comes from, how a run is held to it and what *kind* of
agreement a match is:

* ``input``: the scenario or the airframe sets it (the scripted push and release,
  the pilot's landing time, the ESC start-up fitted to Fig. 6, the calibrated
  rotor lag, the algebra of (32)); a match shows the script is right, not that
  the dynamics reproduce the paper;
* ``result``: the closed-loop dynamics produce it (the tumble in the air, the
  time from the end of the free fall to the handover, the altitude the vehicle
  itself holds, the motors after the landing).

:func:`check` measures a run of the matching scenario (``paper-test-1`` for
VII.A, ``paper-test-2`` for VII.B, found in the Trace's metadata) and returns one
:class:`CheckRow` per statement; the reports of those two scenarios show the rows
(:mod:`flightlog.report.html`), ``flightlog simulate`` prints them.

Flight claims are measured from the release (the scenario's ``t_push +
push_duration``) to the handover (first gamma_R >= 0.5) on the plant's truth
stream: tilt is the angle between the body z axis and the world vertical, from
the quaternion (``cos tilt = 1 - 2 (q_x^2 + q_y^2)``: no Euler angles, no wraps);
turns about the vertical add up the world-z component of each tick's rotation
``2 ln(q_k+1 (x) q_k*)``.  Without a truth stream (a replayed real log) these rows
read the Trace's attitude estimate and say so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import Trace
from controller.params import Airframe
from flightlog.report.context import Trajectory

FloatArray = npt.NDArray[np.float64]
Measured = dict[str, Any]
Measure = Callable[[Measured], tuple[str, bool | None]]

CONTACT_HEIGHT = 0.01
"""[m] a true height below this after the release counts as touching the ground."""

RECOVERY_AFTER_FREE_FALL = 0.4
"""[s] Fig. 6: free fall ends at 8.1 s, gamma_R detects the recovery at about 8.5 s."""

RECOVERY_TOLERANCE = 0.5
"""Relative tolerance on :data:`RECOVERY_AFTER_FREE_FALL` (the paper gives both times as
"t ~", read off Fig. 6 to about 0.1 s each)."""

INPUT, RESULT = "input", "result"


@dataclass(frozen=True, slots=True)
class Claim:
    """One statement of the paper about one of its throws.

    Attributes
    ----------
    quantity : what is compared, in words.
    paper : the paper's value or statement, as it gives it.
    source : where: section, figure (caption or the text about it).
    tolerance : how a run is held to it.
    kind : ``input`` (set by the scenario or airframe: what sets it follows) or
        ``result`` (produced by the closed-loop dynamics).
    measure : ``(measured) -> (this run's value as text, within tolerance?)``;
        None for "reported, not judged".
    """

    quantity: str
    paper: str
    source: str
    tolerance: str
    kind: str
    measure: Measure


@dataclass(frozen=True, slots=True)
class CheckRow:
    """A claim and what this run did."""

    claim: Claim
    run: str
    ok: bool | None

    @property
    def verdict(self) -> str:
        """``yes``, ``no`` or ``-`` (reported, not judged)."""
        return "-" if self.ok is None else ("yes" if self.ok else "no")


def _s(v: float | None) -> str:
    return "none" if v is None else f"{v:.2f} s"


def _near(key: str, target: float, tol: float) -> Measure:
    def f(m: Measured) -> tuple[str, bool | None]:
        v = m.get(key)
        return _s(v), (None if v is None else abs(v - target) <= tol)

    return f


def _recovery(m: Measured) -> tuple[str, bool | None]:
    d = m["recovery_after_ff"]
    if d is None:
        return "no handover after the free fall", False
    rel = d / RECOVERY_AFTER_FREE_FALL - 1.0
    return f"{d:.2f} s ({rel:+.0%})", abs(rel) <= RECOVERY_TOLERANCE


def _qd_switch(m: Measured) -> tuple[str, bool | None]:
    t95, dr, dj = m["t_blend_done"], m["qd_vs_qr_deg"], m["qd_vs_qj_deg"]
    if t95 is None or dr is None or dj is None:
        return "no handover", False
    text = f"on q_r ({dr:.1f} deg) before, on q_j ({dj:.1f} deg) from {t95:.2f} s"
    return text, t95 <= 9.3 and dr < 2.0 and dj < 2.0


def _flight(key: str, fmt: str, want: Callable[[float], bool]) -> Measure:
    def f(m: Measured) -> tuple[str, bool | None]:
        v = m.get(key)
        if v is None:
            return "no flight phase", False
        return fmt.format(v) + m["flight_note"], want(float(v))

    return f


def _turns_test_1(m: Measured) -> tuple[str, bool | None]:
    hand, air = m["turns_hand"], m["turns_flight"]
    if air is None:
        return "no flight phase", False
    total = (hand or 0.0) + air
    return f"{air:.2f} after release + {hand or 0.0:.2f} in the hand = {total:.2f}", air >= 1.8


def _altitude(m: Measured) -> tuple[str, bool | None]:
    err, under = m["hover_error"], m["ramp_undershoot"]
    if err is None:
        return "no hover before the landing", False
    return f"|z - z_usr| <= {err:.2f} m in hover; {under:.2f} m below the ramp", err <= 0.1


def _contact_after(ref: str) -> Measure:
    def f(m: Measured) -> tuple[str, bool | None]:
        if not m["has_truth"]:
            return "no true height in this run", None
        tc, tr = m["t_contact"], m.get(ref)
        if tc is None:
            return "none", True
        return f"first at {tc:.2f} s", tr is not None and tc > tr

    return f


def _order(m: Measured) -> tuple[str, bool | None]:
    a, (b, c), d = m["t_launch"], m["free_fall"], m["t_recovered"]
    text = f"launch {_s(a)}, free fall {_s(b)}-{_s(c)}, recovery {_s(d)}"
    ok = None not in (a, b, c, d) and a <= b < c <= d
    return text, ok


def _motors_after_landing(m: Measured) -> tuple[str, bool | None]:
    w = m["omega_after_reset"]
    if w is None:
        return "no landing reset", None
    return f"max {w:.1f} rad/s after the reset", w == 0.0


def _hardware(m: Measured) -> tuple[str, bool | None]:
    return m["hardware"], None


def _saturation(m: Measured) -> tuple[str, bool | None]:
    return m["saturation"], None


_LAUNCH = "input: the scripted push (gamma_mu detects it)"
_RELEASE = "input: the scripted release"
_ESC = "input: ESC start-up fitted to Fig. 6"
_LAND = "input: the pilot's landing time"
_ALGEBRA = "input: the algebra of (32)"
_COMMON_END = (
    Claim("motors still after the landing reset", "'all the variables are reset'",
          "VII.A, text on Fig. 6", "omega_i = 0", RESULT, _motors_after_landing),
    Claim("rotors at a limit (0 or f_max), motors on", "-", "-", "reported", RESULT,
          _saturation),
    Claim("rotor lag, ESC start-up, scaling", "AR.Drone 2.0, FL-AIR", "VII", "reported",
          "input: the airframe and scaling", _hardware),
)  # fmt: skip

CLAIMS: dict[str, tuple[Claim, ...]] = {
    "paper-test-1": (
        Claim("launch detected (gamma_mu)", "t ~ 7 s", "VII.A text; Fig. 6", "+-0.15 s",
              _LAUNCH, _near("t_launch", 7.0, 0.15)),
        Claim("free fall begins (gamma_a)", "7.3 s", "VII.A: '7.3s < t < 8.1s'; Fig. 6",
              "+-0.15 s", _RELEASE, _near("ff_start", 7.3, 0.15)),
        Claim("free fall ends (gamma_a)", "8.1 s", "VII.A: '7.3s < t < 8.1s'; Fig. 6",
              "+-0.15 s", _ESC, _near("ff_end", 8.1, 0.15)),
        Claim("recovered after the free fall (gamma_R >= 0.5)", "0.4 s (8.1 -> ~8.5 s)",
              "VII.A text; Fig. 6", f"+-{RECOVERY_TOLERANCE:.0%}", RESULT, _recovery),
        Claim("q_j changes sign", "around t ~ 8 s", "VII.A, text on Fig. 8", "+-0.3 s",
              RESULT, _near("qj_flip_near_8", 8.0, 0.3)),
        Claim("q_d follows q_r, then q_j with a smooth switch", "q_r before t ~ 9 s",
              "VII.A, text on Fig. 9", "gamma_R >= 0.95 by 9.3 s; within 2 deg", _ALGEBRA,
              _qd_switch),
        Claim("complete yaw rotations", "two", "Fig. 10 caption; Figs. 13, 14",
              ">= 1.8 turns after release", RESULT, _turns_test_1),
        Claim("far from level in flight", "q_1, q_2 excursions", "VII.A, text on Figs. 11-13",
              "max tilt after release >= 10 deg", RESULT,
              _flight("max_tilt", "{:.0f} deg", lambda v: v >= 10.0)),
        Claim("the vehicle descends to and holds z_usr", "z_usr = 0.5 m",
              "VII.A, text on Fig. 15", "z within 0.1 m in the 2 s before landing", RESULT,
              _altitude),
        Claim("landed, every variable reset", "t ~ 17 s", "VII.A, text on Figs. 6 and 15",
              "+-0.5 s", _LAND, _near("t_reset", 17.0, 0.5)),
        Claim("no ground contact before the landing", "none", "VII.A", "contact after 16.5 s",
              RESULT, _contact_after("landing_window")),
        *_COMMON_END,
    ),
    "paper-test-2": (
        Claim("tossing, free fall, recovery detected", "a), b), c) in order",
              "Fig. 16 caption", "in order", RESULT, _order),
        Claim("tipped over in flight", "roll 'almost 150 deg in multiple occasions'",
              "Fig. 21 caption", "max tilt after release > 135 deg", RESULT,
              _flight("max_tilt", "{:.0f} deg", lambda v: v > 135.0)),
        Claim("episodes past 135 deg in flight", "'multiple occasions'", "Fig. 21 caption",
              ">= 2", RESULT, _flight("episodes_135", "{:.0f}", lambda v: v >= 2)),
        Claim("propellers pointing downwards in flight", "at some times", "VII.B text",
              "tilt > 90 deg after release", RESULT,
              _flight("time_inverted", "{:.2f} s past 90 deg", lambda v: v > 0.0)),
        Claim("turns about the vertical after release", "'spins three times'",
              "Fig. 20 caption; Fig. 23", ">= 3", RESULT,
              _flight("turns_flight", "{:.2f} turns", lambda v: abs(v) >= 3.0)),
        Claim("recovered after the free fall (gamma_R >= 0.5)", "not given", "Fig. 16 c)",
              "reported", RESULT,
              lambda m: (_s(m["recovery_after_ff"]), None)),
        Claim("recovered, no ground contact before", "successfully recovers",
              "VII.B text", "contact after the recovery", RESULT, _contact_after("t_recovered")),
        *_COMMON_END,
    ),
}  # fmt: skip
"""The paper's statements per scenario, in the order the table shows them."""


def scenario_mapping(trace: Trace) -> Mapping[str, Any] | None:
    """The scenario a run flew, as a mapping (closed loop, or a simulated log's provenance)."""
    md = trace.metadata
    for where in (md.get("scenario"), (md.get("flown_by") or {}).get("scenario")):
        if isinstance(where, Mapping):
            return where
    return None


def scenario_of(trace: Trace) -> str | None:
    """The scenario a run flew: the closed-loop metadata, or a simulated log's provenance."""
    md = trace.metadata
    for where in (md.get("scenario"), (md.get("flown_by") or {}).get("scenario")):
        if isinstance(where, Mapping):
            return str(where.get("name")) if where.get("name") else None
        if isinstance(where, str):
            return where
    return None


def _first(t: FloatArray, mask: npt.NDArray[np.bool_]) -> float | None:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if len(idx) else None


def _angle_deg(a: FloatArray, b: FloatArray) -> FloatArray:
    """Rotation angle between two quaternion series [deg] (sign-free: q and -q agree)."""
    d = np.clip(np.abs(np.sum(a * b, axis=1)), 0.0, 1.0)
    return np.asarray(np.degrees(2.0 * np.arccos(d)), dtype=np.float64)


def _episodes(mask: npt.NDArray[np.bool_]) -> int:
    if not len(mask):
        return 0
    return int(np.sum(mask[1:] & ~mask[:-1]) + int(mask[0]))


def _free_fall(t: FloatArray, g_a: FloatArray, t0: float | None) -> tuple[float | None, ...]:
    if t0 is None:
        return (None, None)
    below = (g_a < 0.5) & (t >= t0)
    idx = np.flatnonzero(below)
    if not len(idx):
        return (None, None)
    k = int(idx[0])
    after = np.flatnonzero(~below[k:])
    end = float(t[k + after[0]]) if len(after) else None
    return (float(t[k]), end)


def tilt_deg(q: FloatArray) -> FloatArray:
    """Angle between the body z axis and the world vertical [deg] of ``(N, 4)`` quaternions."""
    c = 1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2)
    return np.asarray(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))), dtype=np.float64)


def turns_about_vertical(q: FloatArray) -> float:
    """Signed turns about the world z axis along a quaternion series (body to world).

    Each step's rotation ``dq = q_k+1 (x) q_k*`` is in world axes; its rotation vector
    ``2 ln dq`` (shortest arc) has a z component, summed over the series, over 2 pi.
    """
    if len(q) < 2:
        return 0.0
    a, b = q[1:], q[:-1]
    w1, v1 = a[:, 0], a[:, 1:]
    w0, v0 = b[:, 0], -b[:, 1:]  # conjugate
    w = w1 * w0 - np.sum(v1 * v0, axis=1)
    v = w1[:, None] * v0 + w0[:, None] * v1 + np.cross(v1, v0)
    sign = np.where(w < 0.0, -1.0, 1.0)
    w, v = w * sign, v * sign[:, None]
    n = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(n, w)
    scale = np.divide(angle, n, out=np.full_like(n, 2.0), where=n > 1e-12)
    return float(np.sum(v[:, 2] * scale) / (2.0 * math.pi))


def _hand_and_release(trace: Trace) -> tuple[float | None, float | None]:
    sc = scenario_mapping(trace)
    hand = (sc or {}).get("hand")
    if not isinstance(hand, Mapping):
        return None, None
    t_push, dur = hand.get("t_push"), hand.get("push_duration")
    t_grab = hand.get("t_grab", 0.0)
    if t_push is None or dur is None:
        return None, None
    return float(t_grab), float(t_push) + float(dur)


def _hardware_text(trace: Trace) -> str:
    params: Mapping[str, Any] = trace.metadata.get("params") or {}
    af: Mapping[str, Any] = params.get("airframe") or {}
    sc: Mapping[str, Any] = params.get("scaling") or {}
    if not af:
        return "not recorded"
    lag, esc = af.get("tau_motor"), af.get("esc_startup")
    lag_s = f"{1000 * float(lag):.1f} ms" if lag is not None else "?"
    esc_s = f"{float(esc):.2f} s" if esc is not None else "?"
    return (
        f"rotor lag {lag_s} (published ~30 ms: see controller.params.ardrone2), "
        f"ESC start-up {esc_s}, scaling {sc.get('name', '?')}"
    )


def _flight_measures(
    m: Measured, t: FloatArray, q: FloatArray, t_rel: float | None, t_end: float, t_grab: float
) -> None:
    if t_rel is None:
        for k in ("max_tilt", "episodes_135", "time_inverted", "turns_flight", "turns_hand"):
            m[k] = None
        return
    fl = (t >= t_rel) & (t <= t_end)
    if not fl.any():
        for k in ("max_tilt", "episodes_135", "time_inverted", "turns_flight", "turns_hand"):
            m[k] = None
        return
    tilt = tilt_deg(q[fl])
    dt = np.diff(t[fl], append=t[fl][-1])
    m["max_tilt"] = float(tilt.max())
    m["episodes_135"] = _episodes(tilt > 135.0)
    m["time_inverted"] = float(np.sum(dt[tilt > 90.0]))
    m["turns_flight"] = turns_about_vertical(q[fl])
    hand = (t >= t_grab) & (t <= t_rel)
    m["turns_hand"] = turns_about_vertical(q[hand]) if hand.any() else 0.0


def _rotor_measures(m: Measured, trace: Trace) -> None:
    """Motor commands after the landing reset; the mixer's rotor thrusts at their limits."""
    t = trace.time
    omega = np.stack([trace[f"omega_{i}"] for i in range(1, 5)], axis=1)
    reset = m["t_reset"]
    m["omega_after_reset"] = float(omega[t > reset].max()) if reset is not None else None
    f = np.stack([trace[f"f_{i}"] for i in range(1, 5)], axis=1)
    f_max = _f_max(trace)
    on = (trace["gamma_mu"] >= 0.5) & (t < (reset if reset is not None else math.inf))
    at_zero, at_max = f <= 1e-9, f >= f_max * (1.0 - 1e-9)
    share = float(np.mean((at_zero | at_max)[on])) if on.any() else 0.0
    text = f"{share:.0%} of rotor commands while the motors are on"
    t_rec = m["t_recovered"]
    if t_rec is not None and len(t) > 1:
        after = on & (t >= t_rec) & (t <= t_rec + 1.0)
        dt = float(np.median(np.diff(t)))
        cut = [float(np.sum(at_zero[after, i]) * dt) for i in range(4)]
        top = [float(np.sum(at_max[after, i]) * dt) for i in range(4)]
        text += (
            "; in the 1 s after the handover at 0 N for "
            + ", ".join(f"{c:.2f}" for c in cut)
            + " s, at f_max for "
            + ", ".join(f"{c:.2f}" for c in top)
            + " s (motors 1-4)"
        )
    m["saturation"] = text


def _f_max(trace: Trace) -> float:
    af: Mapping[str, Any] = (trace.metadata.get("params") or {}).get("airframe") or {}
    return float(af.get("f_max", Airframe().f_max))


def measure(trace: Trace, trajectory: Trajectory | None = None) -> Measured:
    """Everything :data:`CLAIMS` compares, measured on one run (see the module docstring)."""
    t = trace.time
    g_mu, g_a, g_r = trace["gamma_mu"], trace["gamma_a"], trace["gamma_R"]
    q_r, q_j, q_d = (trace.quaternion(k) for k in ("q_r", "q_j", "q_d"))
    t_launch = _first(t, g_mu >= 0.5)
    after = t >= (t_launch if t_launch is not None else math.inf)
    t_rec = _first(t, after & (g_r >= 0.5))
    t95 = _first(t, after & (g_r >= 0.95))
    t_reset = _first(t, (t > t_rec) & (g_mu == 0.0)) if t_rec is not None else None
    end = t_reset if t_reset is not None else float(t[-1])
    m: Measured = {"t_launch": t_launch, "t_recovered": t_rec, "t_blend_done": t95}
    m["t_reset"] = t_reset
    m["ff_start"], m["ff_end"] = m["free_fall"] = _free_fall(t, g_a, t_launch)
    ff_end = m["ff_end"]
    ok_rec = t_rec is not None and ff_end is not None and t_rec >= ff_end
    m["recovery_after_ff"] = t_rec - ff_end if ok_rec else None  # type: ignore[operator]
    before = after & (g_r < 0.01)
    on_j = (g_r > 0.99) & (t < end)
    m["qd_vs_qr_deg"] = float(_angle_deg(q_d[before], q_r[before]).max()) if before.any() else None
    m["qd_vs_qj_deg"] = float(_angle_deg(q_d[on_j], q_j[on_j]).max()) if on_j.any() else None
    flips = t[1:][np.diff(np.sign(q_j[:, 0])) != 0]
    m["qj_flip_near_8"] = float(flips[np.argmin(np.abs(flips - 8.0))]) if len(flips) else None
    t_grab, t_rel = _hand_and_release(trace)
    if trajectory is not None:
        tq, q, m["flight_note"] = trajectory.t, trajectory.attitude, ""
    else:
        tq, q, m["flight_note"] = t, trace.quaternion("q"), " (estimate: no truth)"
    t_stop = t_rec if t_rec is not None else end
    _flight_measures(m, tq, q, t_rel, t_stop, t_grab if t_grab is not None else 0.0)
    _altitude_measures(m, trace, trajectory, t_rec)
    m["landing_window"] = 16.5
    m["has_truth"] = trajectory is not None
    m["t_contact"] = None
    ground = trace.metadata.get("ground")
    if isinstance(ground, Mapping) and ground.get("t_contact") is not None:
        # the contact the Events and the outcome report (flightlog.run.outcome), one number
        m["t_contact"] = float(ground["t_contact"])
    elif trajectory is not None and m["ff_start"] is not None:
        touch = (trajectory.t >= m["ff_start"]) & (trajectory.position[:, 2] < CONTACT_HEIGHT)
        m["t_contact"] = _first(trajectory.t, touch)
    _rotor_measures(m, trace)
    m["hardware"] = _hardware_text(trace)
    return m


def _altitude_measures(
    m: Measured, trace: Trace, traj: Trajectory | None, t_rec: float | None
) -> None:
    """The vehicle's own height (truth when known, else the estimate) against z_usr and z_d."""
    sc = scenario_mapping(trace) or {}
    pilot: Mapping[str, Any] = sc.get("pilot") or {}
    t_land, z_usr = pilot.get("t_land"), pilot.get("z_usr")
    m["hover_error"] = m["ramp_undershoot"] = None
    if t_rec is None or t_land is None or z_usr is None:
        return
    t = trace.time
    z = np.interp(t, traj.t, traj.position[:, 2]) if traj is not None else trace["z"]
    hover = (t >= float(t_land) - 2.0) & (t < float(t_land)) & (t > t_rec)
    ramp = (t >= t_rec) & (t < float(t_land))
    if hover.any():
        m["hover_error"] = float(np.abs(z[hover] - float(z_usr)).max())
    if ramp.any():
        m["ramp_undershoot"] = float(max(0.0, np.max(trace["z_d"][ramp] - z[ramp])))


def check(
    trace: Trace, trajectory: Trajectory | None = None, scenario: str | None = None
) -> list[CheckRow] | None:
    """The paper-vs-run rows for ``trace``, or None when it is not one of the paper's throws."""
    name = scenario or scenario_of(trace)
    claims = CLAIMS.get(name or "")
    if claims is None:
        return None
    m = measure(trace, trajectory)
    return [CheckRow(c, *c.measure(m)) for c in claims]


def row_dict(row: CheckRow) -> dict[str, Any]:
    """One row, JSON-ready (``flightlog simulate --json``)."""
    c = row.claim
    return {"quantity": c.quantity, "paper": c.paper, "source": c.source,
            "tolerance": c.tolerance, "kind": c.kind, "run": row.run, "ok": row.ok}  # fmt: skip


def text_table(rows: list[CheckRow]) -> str:
    """The rows as aligned plain text (``flightlog simulate`` prints it)."""
    head = ("quantity", "paper", "source", "kind", "this run", "ok")
    cells = [
        (r.claim.quantity, r.claim.paper, r.claim.source, r.claim.kind, r.run, r.verdict)
        for r in rows
    ]
    widths = [max(len(c[i]) for c in [head, *cells]) for i in range(len(head))]
    return "\n".join(
        "  ".join(f"{c:<{w}}" for c, w in zip(line, widths, strict=True)).rstrip()
        for line in [head, *cells]
    )


__all__ = [
    "CLAIMS",
    "INPUT",
    "RESULT",
    "CheckRow",
    "Claim",
    "check",
    "measure",
    "row_dict",
    "scenario_mapping",
    "scenario_of",
    "text_table",
    "tilt_deg",
    "turns_about_vertical",
]
