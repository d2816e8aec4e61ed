"""The numbers beside the figures: events, durations, peaks and saturation of one run.

:func:`run_metrics` returns an ordered list of :class:`Metric` (name, value,
unit, meaning) that the HTML shows as a table (side by side for a comparison)
and that ``metrics.json`` holds for scripts.  A value is None when the run has
no such event (e.g. no recovery) or signal (e.g. no altitude).  Values are in the
units of :data:`controller.layout.COLUMN_UNITS`, like the Trace and the console
(angles in rad); the table shows angles in degrees beside them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from controller import COLUMN_UNITS, MIN_FREE_FALL, Trace
from flightlog.log.verdict import log_verdict
from flightlog.report.figures.actuation import limits, until_crash
from flightlog.run.outcome import run_outcome

FloatArray = npt.NDArray[np.float64]

U = COLUMN_UNITS
SATURATION_TOL = 1e-6
"""A rotor within this fraction of 0 or ``f_max`` counts as saturated."""


@dataclass(frozen=True, slots=True)
class Metric:
    """One row of the metrics table."""

    key: str
    label: str
    value: float | int | bool | str | None
    unit: str = ""
    digits: int = 3
    degrees: bool = False
    """An angle (rad) or angular rate (rad/s): the table also shows it in degrees."""

    def text(self) -> str:
        """The value formatted for the table ('—' when undefined)."""
        if self.value is None or (isinstance(self.value, float) and not np.isfinite(self.value)):
            return "—"
        if isinstance(self.value, bool):
            return "yes" if self.value else "no"
        if isinstance(self.value, int | str):
            return str(self.value)
        text = f"{self.value:.{self.digits}f}"
        if self.degrees:
            text += f" ({np.degrees(self.value):.1f}{'°/s' if self.unit == 'rad/s' else '°'})"
        return text


def _max(x: FloatArray) -> float | None:
    finite = x[np.isfinite(x)]
    return float(finite.max()) if finite.size else None


def _min(x: FloatArray) -> float | None:
    finite = x[np.isfinite(x)]
    return float(finite.min()) if finite.size else None


def _norm(tr: Trace, prefix: str) -> FloatArray:
    return np.sqrt(sum(tr[f"{prefix}_{c}"] ** 2 for c in "xyz"))


def first_fall_after(tr: Trace, t: float | None) -> tuple[float, float] | None:
    """The first free fall (:data:`controller.MIN_FREE_FALL` or longer) from ``t`` on."""
    if t is None:
        return None
    return next(((a, b) for a, b in tr.events.free_falls if a >= t), None)


def outcome_metrics(trace: Trace) -> list[Metric]:
    """What the run came to (:func:`flightlog.run.outcome.run_outcome`), as table rows."""
    o = run_outcome(trace)
    known = o["ground_source"] is not None
    recorded = trace.metadata.get("mode") == "open-loop"
    whose = " (recorded flight)" if recorded else ""
    origin = f" ({o['ground_origin']})" if known and not recorded else ""
    return [
        Metric(
            "outcome",
            ("outcome of the recorded flight, not this controller's" if recorded else "outcome")
            + origin,
            o["category"] if known else "ground contact unknown",
        ),
        Metric("crashed", "crashed" + whose, o["crashed"]),
        Metric("t_contact", "first ground contact after release" + whose, o["t_contact"], "s"),
        Metric("impact_speed", "impact speed at that contact" + whose, o["impact_speed"], "m/s", 2),
        Metric("t_landed", "landed" + whose, o["t_landed"], "s"),
        Metric("resets", "controller resets (after landing)", o["resets"]),
        Metric("anomalies", "anomalies (see Events)", len(trace.events.anomalies)),
    ]


def _saturation(tr: Trace) -> tuple[float | None, float | None]:
    """Fractions of motors-on ticks (gamma_mu >= 0.5) with a rotor at 0 or f_max, and F at F_max."""
    on = tr["gamma_mu"] >= 0.5
    if not on.any():
        return None, None
    lim = limits(tr)
    f = np.stack([tr[f"f_{i}"] for i in range(1, 5)], axis=1)[on]
    tol = SATURATION_TOL * lim["f_max"]
    rotor = (f >= lim["f_max"] - tol) | (f <= tol)
    F = tr["F"][on]
    return float(rotor.any(axis=1).mean()), float((lim["F_max"] * (1 - SATURATION_TOL) <= F).mean())


def _rms_error_after(tr: Trace, t: float | None) -> float | None:
    if t is None:
        return None
    sel = tr.time >= t
    if not sel.any():
        return None
    e = _norm(tr, "err")[sel]
    return float(np.sqrt(np.nanmean(e**2)))


SETTLE_RATE = 10.0
"""[deg/s] settled: the body rate stays below this ..."""
SETTLE_ERROR = 5.0
"""[deg] ... and the attitude error below this."""
NEAR_GROUND = 0.15
"""[m] below this measured height the vehicle is landing: the handover's window ends."""


def handover_window(tr: Trace, t_rec: float | None) -> npt.NDArray[np.bool_] | None:
    """Ticks from the handover (gamma_R >= 0.5) until the motors stop or the vehicle lands.

    The window ends at the first tick where gamma_mu drops below 0.5 (the landing
    reset) or the measured height goes below :data:`NEAR_GROUND`, whichever is first.
    """
    if t_rec is None:
        return None
    t = tr.time
    after = t >= t_rec
    stop = after & ((tr["gamma_mu"] < 0.5) | (tr["z"] < NEAR_GROUND))
    end = t[np.flatnonzero(stop)[0]] if stop.any() else np.inf
    sel = after & (t < end)
    return sel if sel.sum() > 1 else None


def settling(tr: Trace, t_rec: float | None) -> tuple[float | None, float | None]:
    """(settling time [s], residual body-rate RMS [deg/s]) after the handover.

    Settling time: from the handover until ‖Ω‖ <= :data:`SETTLE_RATE` and the
    attitude error <= :data:`SETTLE_ERROR` for the rest of the window
    (:func:`handover_window`); None if it never settles.  The RMS is of ‖Ω‖
    over the whole window: a lightly damped ringing shows in both.
    """
    sel = handover_window(tr, t_rec)
    if sel is None or t_rec is None:
        return None, None
    t = tr.time[sel]
    rate = np.degrees(_norm(tr, "gyro"))[sel]
    err = np.degrees(_norm(tr, "err"))[sel]
    outside = (rate > SETTLE_RATE) | (err > SETTLE_ERROR)
    rms = float(np.sqrt(np.mean(rate**2)))
    if not outside.any():
        return 0.0, rms
    last = int(np.flatnonzero(outside)[-1])
    if last == len(t) - 1:
        return None, rms
    return float(t[last + 1] - t_rec), rms


def run_metrics(trace: Trace) -> list[Metric]:
    """Events, durations, peaks and saturation of ``trace`` (see the module docstring)."""
    tr, ev = trace, trace.events
    t = tr.time
    dt = np.diff(t)
    fall = first_fall_after(tr, ev.t_launch)
    durations = [b - a for a, b in ev.free_falls]
    verdict = log_verdict(tr)
    thrown = verdict is None or verdict.is_throw
    t_rec = ev.t_recovered if thrown else None  # a non-throw's handover is no recovery
    rotor_sat, thrust_sat = _saturation(tr)
    z = until_crash(tr, "z")
    t_settle, rate_rms = settling(tr, t_rec)

    def since(a: float | None) -> float | None:
        """Time [s] from ``a`` to the first recovery at or after it."""
        if a is None or not thrown:
            return None
        return next((t - a for t in ev.recoveries if t >= a), None)

    return [
        *outcome_metrics(tr),
        Metric("duration", "duration", float(t[-1] - t[0]), "s", 2),
        Metric("ticks", "controller ticks", len(tr), ""),
        Metric(
            "rate", "median tick rate", float(1.0 / np.median(dt)) if len(dt) else None, "Hz", 1
        ),
        Metric("launches", "launches detected (a)", len(ev.launches)),
        Metric("t_launch", "first launch t_launch", ev.t_launch, "s"),
        Metric("free_falls", f"free falls of ≥ {MIN_FREE_FALL:g} s (b)", len(ev.free_falls)),
        Metric(
            "brief_dips", f"γ_a dips shorter than {MIN_FREE_FALL:g} s (not events)", ev.brief_dips
        ),
        Metric(
            "t_free_fall",
            "first free fall after launch: start",
            None if fall is None else fall[0],
            "s",
        ),
        Metric(
            "free_fall_duration",
            "first free fall after launch: duration",
            None if fall is None else fall[1] - fall[0],
            "s",
        ),
        Metric(
            "longest_free_fall", "longest free fall", max(durations) if durations else None, "s"
        ),
        Metric("total_free_fall", "total free-fall time", float(sum(durations)), "s"),
        Metric("recoveries", "recoveries after a launch (c)", len(ev.recoveries))
        if thrown
        else Metric(
            "recoveries",
            f"handovers γ_R ≥ 0.5 (the log is a {verdict.kind if verdict else '?'}: no recovery)",
            len(ev.recoveries),
        ),
        Metric("t_recovered", "first recovery t_recovered", t_rec, "s"),
        Metric("recovery_after_launch", "recovery time after launch", since(ev.t_launch), "s"),
        Metric(
            "recovery_after_fall",
            "recovery time after the end of that free fall",
            None if fall is None else since(fall[1]),
            "s",
        ),
        Metric("gamma_R_end", "γ_R at the end", float(tr["gamma_R"][-1]), ""),
        Metric("max_acc", "max ‖a‖", _max(tr["acc_norm"]), U["acc_norm"], 2),
        Metric("max_rate", "max body rate ‖Ω‖", _max(_norm(tr, "gyro")), U["gyro_x"], 2, True),
        Metric(
            "max_error",
            "max attitude error ‖2 ln(q_d* q)‖",
            _max(_norm(tr, "err")),
            U["err_x"],
            3,
            True,
        ),
        Metric(
            "rms_error_recovered",
            "RMS attitude error after recovery",
            _rms_error_after(tr, t_rec),
            U["err_x"],
            4,
            True,
        ),
        Metric(
            "settling_time",
            f"settling after recovery (‖Ω‖ ≤ {SETTLE_RATE:g} °/s, error ≤ {SETTLE_ERROR:g}°)",
            t_settle,
            "s",
            2,
        ),
        Metric("rate_rms_recovered", "RMS body rate ‖Ω‖ after recovery", rate_rms, "°/s", 2),
        *[
            Metric(f"max_tau_{c}", f"max |τ_{c}|", _max(np.abs(tr[f"tau_{c}"])), U["tau_x"], 4)
            for c in "xyz"
        ],
        Metric(
            "max_omega",
            "max motor speed",
            _max(np.stack([tr[f"omega_{i}"] for i in range(1, 5)])),
            U["omega_1"],
            1,
        ),
        Metric(
            "rotor_saturation",
            "rotor saturation (any f_i at 0 or f_max, motors on)",
            rotor_sat,
            "fraction",
        ),
        Metric("thrust_saturation", "thrust at F_max (motors on)", thrust_sat, "fraction"),
        Metric("z_min", "min altitude (estimate, until any crash)", _min(z), U["z"], 2),
        Metric("z_max", "max altitude (estimate, until any crash)", _max(z), U["z"], 2),
    ]


def metrics_dict(metrics: list[Metric]) -> dict[str, Any]:
    """``{key: {"value", "unit", "label"}}`` for ``metrics.json``."""
    return {m.key: {"value": m.value, "unit": m.unit, "label": m.label} for m in metrics}
