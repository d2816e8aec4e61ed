"""The paper's two experiments against a run: the "paper vs this run" table.

Section VII of Abaunza & Castillo states what its two AR.Drone throws did, in
the text and the captions of Figs. 5-23.  :data:`CLAIMS` writes each statement
down once, with where it comes from and how a run is held to it;
:func:`check` measures a run of the matching scenario (``paper-test-1`` for
VII.A, ``paper-test-2`` for VII.B, found in the Trace's metadata) and returns
one :class:`CheckRow` per statement.  The reports of those two scenarios show
the rows as a table (:mod:`flightlog.report.html`), ``flightlog simulate``
prints them.

Measured from the Trace: launch (first gamma_mu >= 0.5), the free fall (the
first interval with gamma_a < 0.5 after it), the recovery (first gamma_R >= 0.5
after the launch), q_d against q_r and q_j, q_0 sign changes, ZYX Euler angles
(wrapped and unwrapped), cos(theta_xy), z_d and the landing reset (gamma_mu back
to 0 after the recovery).  Ground contact needs the true height, so only runs
with a trajectory (simulated logs, closed-loop runs) can show it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import Trace
from controller.quaternion import euler_zyx_array
from flightlog.report.context import Trajectory

FloatArray = npt.NDArray[np.float64]
Measured = dict[str, Any]

CONTACT_HEIGHT = 0.01
"""[m] a true height below this after the release counts as touching the ground."""


@dataclass(frozen=True, slots=True)
class Claim:
    """One statement of the paper about one of its throws.

    Attributes
    ----------
    quantity : what is compared, in words.
    paper : the paper's value or statement, as it gives it.
    source : where: section, figure (caption or the text about it).
    tolerance : how a run is held to it.
    measure : ``(measured) -> (this run's value as text, within tolerance?)``;
        None for "cannot tell from this run".
    """

    quantity: str
    paper: str
    source: str
    tolerance: str
    measure: Callable[[Measured], tuple[str, bool | None]]


@dataclass(frozen=True, slots=True)
class CheckRow:
    """A claim and what this run did."""

    claim: Claim
    run: str
    ok: bool | None

    @property
    def verdict(self) -> str:
        """``yes``, ``no`` or ``-`` (cannot tell from this run)."""
        return "-" if self.ok is None else ("yes" if self.ok else "no")


def _s(v: float | None) -> str:
    return "none" if v is None else f"{v:.2f} s"


def _near(key: str, target: float, tol: float) -> Callable[[Measured], tuple[str, bool | None]]:
    def f(m: Measured) -> tuple[str, bool | None]:
        v = m.get(key)
        return _s(v), (None if v is None else abs(v - target) <= tol)

    return f


def _qd_switch(m: Measured) -> tuple[str, bool | None]:
    t95, dr, dj = m["t_blend_done"], m["qd_vs_qr_deg"], m["qd_vs_qj_deg"]
    if t95 is None or dr is None or dj is None:
        return "no handover", False
    text = f"on q_r ({dr:.1f} deg) before, on q_j ({dj:.1f} deg) from {t95:.2f} s"
    return text, t95 <= 9.3 and dr < 2.0 and dj < 2.0


def _xy(m: Measured) -> tuple[str, bool | None]:
    qx, qy = m["max_qx"], m["max_qy"]
    return f"max |q_1| {qx:.2f}, |q_2| {qy:.2f}", min(qx, qy) >= 0.1


def _ramp(m: Measured) -> tuple[str, bool | None]:
    z0, zend, mono = m["z0"], m["z_d_end"], m["z_d_monotone"]
    if z0 is None or zend is None:
        return "no handover", False
    return f"z_d from {z0:.2f} m down to {zend:.2f} m, held", mono and abs(zend - 0.5) < 0.01


def _contact_after(ref: str) -> Callable[[Measured], tuple[str, bool | None]]:
    def f(m: Measured) -> tuple[str, bool | None]:
        if not m["has_truth"]:
            return "no true height in this run", None
        tc, tr = m["t_contact"], m.get(ref)
        if tc is None:
            return "none", True
        return f"first at {tc:.2f} s", tr is not None and tc > tr

    return f


def _count(key: str, want: Callable[[int], bool], unit: str) -> Callable[[Measured], Any]:
    return lambda m: (f"{m[key]} {unit}", want(int(m[key])))


def _order(m: Measured) -> tuple[str, bool | None]:
    a, (b, c), d = m["t_launch"], m["free_fall"], m["t_recovered"]
    text = f"launch {_s(a)}, free fall {_s(b)}-{_s(c)}, recovery {_s(d)}"
    ok = None not in (a, b, c, d) and a <= b < c <= d
    return text, ok


CLAIMS: dict[str, tuple[Claim, ...]] = {
    "paper-test-1": (
        Claim("launch detected (gamma_mu)", "t ~ 7 s", "VII.A text; Fig. 6", "+-0.15 s",
              _near("t_launch", 7.0, 0.15)),
        Claim("free fall begins (gamma_a)", "7.3 s", "VII.A: '7.3s < t < 8.1s'; Fig. 6",
              "+-0.15 s", _near("ff_start", 7.3, 0.15)),
        Claim("free fall ends (gamma_a)", "8.1 s", "VII.A: '7.3s < t < 8.1s'; Fig. 6",
              "+-0.15 s", _near("ff_end", 8.1, 0.15)),
        Claim("recovered, handed to the pilot (gamma_R >= 0.5)", "t ~ 8.5 s",
              "VII.A text; Fig. 6", "+-0.3 s", _near("t_recovered", 8.5, 0.3)),
        Claim("q_j changes sign", "around t ~ 8 s", "VII.A, text on Fig. 8", "+-0.3 s",
              _near("qj_flip_near_8", 8.0, 0.3)),
        Claim("q_d follows q_r, then q_j with a smooth switch", "q_r before t ~ 9 s",
              "VII.A, text on Fig. 9", "gamma_R >= 0.95 by 9.3 s; within 2 deg", _qd_switch),
        Claim("complete rotations (q_0 sign changes)", "two", "Fig. 10 caption; Fig. 13",
              "exactly 2", _count("q0_sign_changes", lambda n: n == 2, "sign changes")),
        Claim("Euler yaw discontinuities", "two 360 deg rotations", "Fig. 14 caption",
              "exactly 2", _count("yaw_wraps", lambda n: n == 2, "wraps")),
        Claim("far from the reference in x and y at launch", "q_1, q_2 excursions",
              "VII.A, text on Figs. 11-13", "max |q_1|, |q_2| >= 0.1", _xy),
        Claim("altitude ramps down to z_usr", "z_usr = 0.5 m", "VII.A, text on Fig. 15",
              "z_d monotone, ends at 0.5 m", _ramp),
        Claim("landed, every variable reset", "t ~ 17 s", "VII.A, text on Figs. 6 and 15",
              "+-0.5 s", _near("t_reset", 17.0, 0.5)),
        Claim("no ground contact before the landing", "none", "VII.A", "contact after 16.5 s",
              _contact_after("landing_window")),
    ),
    "paper-test-2": (
        Claim("tossing, free fall, recovery detected", "a), b), c) in order",
              "Fig. 16 caption", "in order", _order),
        Claim("roll beyond 140 deg", "almost 150 deg in multiple occasions",
              "Fig. 21 caption", "2 or more episodes",
              _count("roll140_episodes", lambda n: n >= 2, "episodes")),
        Claim("pitch near vertical", "approaching 90 deg several times", "Fig. 22 caption",
              "|pitch| > 80 deg", lambda m: (f"{m['max_pitch']:.0f} deg", m["max_pitch"] > 80)),
        Claim("yaw turns before stabilising", "three", "Fig. 20 caption; Fig. 23",
              ">= 3 turns", lambda m: (f"{m['yaw_turns']:.1f} turns", m["yaw_turns"] >= 3.0)),
        Claim("propellers pointing downwards", "at some times", "VII.B text",
              "cos(theta_xy) < 0", lambda m: (f"min cos {m['min_cos']:.2f}", m["min_cos"] < 0)),
        Claim("each q_0 sign change a 360 deg rotation", "several", "Fig. 17 caption",
              "reported", lambda m: (f"{m['q0_sign_changes']} sign changes", None)),
        Claim("recovered, no ground contact before", "successfully recovers",
              "VII.B text", "contact after the recovery", _contact_after("t_recovered")),
    ),
}  # fmt: skip
"""The paper's statements per scenario, in the order the table shows them."""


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


def _plateau(x: FloatArray) -> float:
    """The value ``x`` holds for the longest run of equal samples (the hover's z_d)."""
    edges = np.flatnonzero(np.diff(x) != 0.0) + 1
    starts = np.concatenate([[0], edges])
    lengths = np.diff(np.concatenate([starts, [len(x)]]))
    return float(x[starts[int(np.argmax(lengths))]])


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


def measure(trace: Trace, trajectory: Trajectory | None = None) -> Measured:
    """Everything :data:`CLAIMS` compares, measured on one run (see the module docstring)."""
    t = trace.time
    g_mu, g_a, g_r = trace["gamma_mu"], trace["gamma_a"], trace["gamma_R"]
    q, q_r, q_j, q_d = (trace.quaternion(k) for k in ("q", "q_r", "q_j", "q_d"))
    t_launch = _first(t, g_mu >= 0.5)
    after = t >= (t_launch if t_launch is not None else math.inf)
    t_rec = _first(t, after & (g_r >= 0.5))
    t95 = _first(t, after & (g_r >= 0.95))
    t_reset = _first(t, (t > t_rec) & (g_mu == 0.0)) if t_rec is not None else None
    end = t_reset if t_reset is not None else float(t[-1])
    flight = after & (t <= (t_rec if t_rec is not None else end))
    m: Measured = {"t_launch": t_launch, "t_recovered": t_rec, "t_blend_done": t95}
    m["t_reset"] = t_reset
    m["ff_start"], m["ff_end"] = m["free_fall"] = _free_fall(t, g_a, t_launch)
    before = after & (g_r < 0.01)
    on_j = (g_r > 0.99) & (t < end)
    m["qd_vs_qr_deg"] = float(_angle_deg(q_d[before], q_r[before]).max()) if before.any() else None
    m["qd_vs_qj_deg"] = float(_angle_deg(q_d[on_j], q_j[on_j]).max()) if on_j.any() else None
    upto = t <= (t95 if t95 is not None else end)
    m["q0_sign_changes"] = int(np.sum(np.diff(np.sign(q[upto, 0])) != 0))
    flips = t[1:][np.diff(np.sign(q_j[:, 0])) != 0]
    m["qj_flip_near_8"] = float(flips[np.argmin(np.abs(flips - 8.0))]) if len(flips) else None
    euler = euler_zyx_array(q)
    yaw_u = np.unwrap(euler[:, 2])
    m["yaw_wraps"] = int(np.sum(np.abs(np.diff(euler[upto, 2])) > math.pi))
    m["yaw_turns"] = float(np.ptp(yaw_u[flight]) / (2 * math.pi)) if flight.any() else 0.0
    m["roll140_episodes"] = _episodes(np.abs(euler[flight, 0]) > math.radians(140.0))
    m["max_pitch"] = float(np.degrees(np.abs(euler[flight, 1])).max()) if flight.any() else 0.0
    m["min_cos"] = float(trace["cos_xy"][flight].min()) if flight.any() else 1.0
    m["max_qx"] = float(np.abs(q[flight, 1]).max()) if flight.any() else 0.0
    m["max_qy"] = float(np.abs(q[flight, 2]).max()) if flight.any() else 0.0
    z_d = trace["z_d"]
    ramp = (t >= (t_rec if t_rec is not None else math.inf)) & (t < end)
    m["z0"] = float(z_d[ramp][0]) if ramp.any() else None
    m["z_d_end"] = _plateau(z_d[ramp]) if ramp.any() else None
    m["z_d_monotone"] = bool(np.all(np.diff(z_d[ramp]) <= 1e-9)) if ramp.any() else False
    m["landing_window"] = 16.5
    m["has_truth"] = trajectory is not None
    m["t_contact"] = None
    if trajectory is not None and m["ff_start"] is not None:
        touch = (trajectory.t >= m["ff_start"]) & (trajectory.position[:, 2] < CONTACT_HEIGHT)
        m["t_contact"] = _first(trajectory.t, touch)
    return m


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
            "tolerance": c.tolerance, "run": row.run, "ok": row.ok}  # fmt: skip


def text_table(rows: list[CheckRow]) -> str:
    """The rows as aligned plain text (``flightlog simulate`` prints it)."""
    head = ("quantity", "paper", "source", "this run", "ok")
    cells = [(r.claim.quantity, r.claim.paper, r.claim.source, r.run, r.verdict) for r in rows]
    widths = [max(len(c[i]) for c in [head, *cells]) for i in range(len(head))]
    return "\n".join(
        "  ".join(f"{c:<{w}}" for c, w in zip(line, widths, strict=True)).rstrip()
        for line in [head, *cells]
    )


__all__ = [
    "CLAIMS",
    "CheckRow",
    "Claim",
    "check",
    "measure",
    "row_dict",
    "scenario_of",
    "text_table",
]
