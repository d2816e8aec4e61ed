"""Altitude (Fig. 15), rates and attitude error, and actuation figures.

* :func:`altitude`: measured altitude ``z`` with the reference ``z_d`` of
  (49)-(51), and the vertical speed (Fig. 15).  Left out (with a note in the
  report) when the log has no altitude.
* :func:`rates_error`: gyro body rates and the attitude error
  ``2 ln(q_d* (x) q)`` that drives (37), in degrees (per second).
* :func:`actuation`: torque (37) [N m], thrust (8) [N] with its limits, rotor
  thrusts (42) [N] with 0 and ``f_max`` (shaded where a rotor command sits at one of
  them while the motors are on: saturated), motor speeds: the command of (47) dashed
  and, for a simulated run, the plant's actual rotor speed solid, so the ESC start-up
  (command up, rotor at 0) and the rotor lag show.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from controller import Trace
from controller.params import Airframe, G, Recovery
from flightlog.report.context import ReportContext
from flightlog.report.style import (
    COMPONENT,
    MOTOR,
    MOTOR_WIDTHS,
    SIGNAL,
    MultiHandle,
    event_handles,
    legend_above,
    run_handles,
)

_LIMIT = "#7f7f7f"
_GROUND = "#8c6d31"
_TRUTH = "#c7c7c7"
_NORM = "#000000"
_SATURATED = "#d62728"
DEG = 180.0 / np.pi
FloatArray = npt.NDArray[np.float64]


def _legend(
    ctx: ReportContext, fig: Figure, axes: list[Axes], ncols: int, extra: list[Any] | None = None
) -> None:
    """Figure legend: the labelled lines of ``axes`` once each, ``extra``, runs, events."""
    handles: list[Any] = []
    seen: set[str] = set()
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in seen and isinstance(h, Line2D):  # run A's line: solid or dashed
                seen.add(lab)
                handles.append(h)
    handles += extra or []
    legend_above(
        fig, handles + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels), ncols
    )


def _xyz(label: str) -> MultiHandle:
    """A legend entry in the x, y, z colours."""
    return MultiHandle(tuple(Line2D([], [], color=COMPONENT[c]) for c in "xyz"), label)


def altitude_reason(ctx: ReportContext) -> str | None:
    """Why the altitude figure is left out, or None when it is drawn."""
    if ctx.has("z"):
        return None
    return (
        "the log has no altitude (no range finder, barometer or position stream), so z is undefined"
    )


def _on_ground_after(trace: Trace) -> float | None:
    """Time [s] from which the vehicle lies on the ground for good (a crash), or None."""
    g = trace.events.ground
    if g is None or not g.crashed:
        return None
    return g.t_crash if g.t_crash is not None else g.t_contact


def until_crash(trace: Trace, name: str) -> FloatArray:
    """Signal ``name`` with NaN after a crash (a crashed vehicle's estimates drift on)."""
    y = trace[name].copy()
    t_down = _on_ground_after(trace)
    if t_down is not None:
        y[trace.time > t_down] = np.nan
    return y


def above_ground(trace: Trace, name: str) -> FloatArray:
    """An estimate (``z`` or ``z_dot``) as drawn: every value up to a crash, none after it.

    The altitude filter keeps integrating after the vehicle hit the ground (the
    estimate of a crashed run runs tens of metres underground), so nothing is drawn
    after a crash; before it, a value below ``z = 0`` is drawn like any other (a real
    log's zero is its EKF origin or take-off point, not the ground: test.ulg's local
    position dips to -0.12 m) and the figure marks the band below zero.
    """
    return until_crash(trace, name)


def altitude_caption(ctx: ReportContext) -> str:
    """What the altitude figure shows for this report (truth or not, what is left out)."""
    parts = [
        "Estimated altitude z (what the controller is fed) with the reference z_d of (49)-(51) "
        "(held at z_usr until the recovery, then a ramp at v_zr down from z0), and the "
        "vertical speed."
    ]
    if any(r.trajectory is not None for r in ctx.runs):
        parts.append("Wide grey: the plant's true height.")
    for run in ctx.runs:
        t_down = _on_ground_after(run.trace)
        if t_down is None:
            continue
        z = run.trace["z"][run.trace.time > t_down]
        low = float(np.nanmin(z)) if np.isfinite(z).any() else None
        who = f"{run.label}: " if ctx.compare else ""
        deep = f" (it would reach {low:.1f} m)" if low is not None and low < 0 else ""
        parts.append(
            f"{who}The vehicle crashed at {t_down:.2f} s (d); the estimates are not drawn after "
            f"it, since the filter keeps integrating a vehicle lying on the ground{deep}."
        )
    parts.append(
        "Every value is drawn; the hatched band is z < 0, below the log's altitude origin "
        "(its z = 0, which need not be the ground)."
    )
    return " ".join(parts)


def _below_zero(ax: Axes, drawn: list[FloatArray]) -> None:
    """Axis limits that include every drawn value, and the band below ``z = 0`` marked."""
    finite = [z[np.isfinite(z)] for z in drawn]
    low = min((float(z.min()) for z in finite if z.size), default=0.0)
    high = max((float(z.max()) for z in finite if z.size), default=1.0)
    pad = 0.05 * max(high - min(low, 0.0), 0.1)
    bottom = min(low, 0.0) - pad
    ax.set_ylim(bottom, max(ax.get_ylim()[1], high + pad))
    ax.axhspan(bottom, 0.0, facecolor="#d9d9d9", alpha=0.35, hatch="//", edgecolor="#bdbdbd",
               lw=0, zorder=0)  # fmt: skip
    if low < 0.0:
        ax.annotate(f"z < 0 (lowest {low:.2f} m)", xy=(0.005, 0.0), xycoords=("axes fraction",
                    "data"), xytext=(0, -10), textcoords="offset points", fontsize=7,
                    color="#636363", va="top")  # fmt: skip


def altitude(ctx: ReportContext) -> Figure:
    """Fig. 15: altitude z (estimate; truth when known) with its reference z_d, vertical speed."""
    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for k, run in enumerate(ctx.runs):
        tr = run.trace
        traj = run.trajectory
        if traj is not None:  # underneath, wide and light: the estimate stays readable on it
            z_true = np.interp(tr.time, traj.t, traj.position[:, 2], left=np.nan, right=np.nan)
            ctx.line(top, k, z_true, colour=_TRUTH, label="z true (plant)", lw=3.2)
        ctx.line(top, k, above_ground(tr, "z"), colour=SIGNAL["z"], label="z altitude (estimate)",
                 lw=1.3)  # fmt: skip
        ctx.line(top, k, "z_d", colour=SIGNAL["z_d"], label="z_d reference (51)", desired=True)
        ctx.line(bottom, k, above_ground(tr, "z_dot"), colour=SIGNAL["z_dot"],
                 label="ż vertical speed (estimate)", lw=1.3)  # fmt: skip
    top.axhline(0.0, color=_GROUND, lw=1.2)
    _below_zero(top, [above_ground(r.trace, "z") for r in ctx.runs])
    top.set_ylabel("altitude [m]")
    bottom.set_ylabel("vertical speed [m/s]")
    bottom.axhline(0.0, color=_LIMIT, lw=0.8)
    ctx.decorate([top, bottom], letters_on=[top])
    ground = Line2D([], [], color=_GROUND, lw=1.2, label="z = 0 (the log's altitude origin)")
    _legend(ctx, fig, [top, bottom], ncols=3, extra=[ground])
    return fig


def rates_error(ctx: ReportContext) -> Figure:
    """Body rates (gyro) and the attitude error 2 ln(q_d* q) of (37), in degrees."""
    fig = Figure(figsize=(10.0, 5.8), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    gyro_runs = (
        range(1) if ctx.same_signal(["gyro_x", "gyro_y", "gyro_z"]) else range(len(ctx.runs))
    )
    for k in gyro_runs:
        for c in "xyz":
            ctx.line(
                top,
                k,
                f"gyro_{c}",
                scale=DEG,
                colour=COMPONENT[c],
                label=f"Ω_{c}",
                lw=1.0,
            )
    for k, run in enumerate(ctx.runs):
        for c in "xyz":
            ctx.line(
                bottom,
                k,
                f"err_{c}",
                scale=DEG,
                colour=COMPONENT[c],
                label=f"e_{c}",
                lw=1.1,
            )
        tr = run.trace
        norm = np.sqrt(tr["err_x"] ** 2 + tr["err_y"] ** 2 + tr["err_z"] ** 2)
        ctx.line(bottom, k, norm, scale=DEG, colour=_NORM, lw=1.5, label="‖e‖")
    top.set_ylabel("body rate Ω [°/s]")
    bottom.set_ylabel("error 2 ln(q_d* ⊗ q) [°]")
    ctx.decorate([top, bottom], letters_on=[top])
    signals = [
        _xyz("Ω_x, Ω_y, Ω_z body rates (gyro)"),
        _xyz("e_x, e_y, e_z attitude error"),
        Line2D([], [], color=_NORM, lw=1.5, label="‖e‖ error angle"),
    ]
    legend_above(fig, signals + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels), 3)
    return fig


def limits(trace: Trace) -> dict[str, float]:
    """Thrust limits [N] of the run: ``F_min``, ``F_max`` of (8) and the rotor's ``f_max``."""
    params: dict[str, Any] = trace.metadata.get("params", {})
    af: dict[str, Any] = params.get("airframe", {})
    rec: dict[str, Any] = params.get("recovery", {})
    d_af, d_rec = Airframe(), Recovery()
    mass = float(af.get("mass", d_af.mass))
    f_max = float(af.get("f_max", d_af.f_max))
    return {
        "F_min": float(rec.get("F_min_weight", d_rec.F_min_weight)) * mass * G,
        "F_max": float(rec.get("F_max_fraction", d_rec.F_max_fraction)) * 4.0 * f_max,
        "f_max": f_max,
        "k_f": float(af.get("k_f", d_af.k_f)),
        "weight": mass * G,
    }


def saturated(trace: Trace, f_max: float) -> npt.NDArray[np.bool_]:
    """Ticks where a rotor command of (42) sits at 0 or ``f_max`` while gamma_mu >= 0.5."""
    f = np.stack([trace[f"f_{i}"] for i in range(1, 5)], axis=1)
    at = (f <= 1e-9) | (f >= f_max * (1.0 - 1e-9))
    return np.asarray(at.any(axis=1) & (trace["gamma_mu"] >= 0.5))


def actual_rotor(ctx: ReportContext, k: int) -> FloatArray | None:
    """Run ``k``'s true rotor speeds on its Trace ticks ``(N, 4)`` [rad/s], None if unknown."""
    traj = ctx.runs[k].trajectory
    if traj is None or traj.rotor is None or len(traj.t) < 2:
        return None
    t = ctx.runs[k].trace.time
    cols = [np.interp(t, traj.t, traj.rotor[:, i], left=np.nan, right=np.nan) for i in range(4)]
    return np.stack(cols, axis=1)


def actuation(ctx: ReportContext) -> Figure:
    """Torque, total thrust, rotor thrusts (saturation shaded) and motor speeds (commanded
    dashed, actual solid)."""
    fig = Figure(figsize=(10.0, 9.4), layout="constrained")
    tau_ax, F_ax, f_ax, w_ax = fig.subplots(4, 1, sharex=True)
    lim = limits(ctx.runs[0].trace)
    has_actual = False
    for k in range(len(ctx.runs)):
        for c in "xyz":
            ctx.line(tau_ax, k, f"tau_{c}", colour=COMPONENT[c], label=f"τ_{c}", lw=1.0)
        ctx.line(F_ax, k, "F", colour=SIGNAL["F"], label="F total thrust (8)", lw=1.2)
        actual = actual_rotor(ctx, k)
        has_actual = has_actual or actual is not None
        for i in range(4):
            lw = MOTOR_WIDTHS[i]
            ctx.line(f_ax, k, f"f_{i + 1}", colour=MOTOR[i], label=f"motor {i + 1}", lw=lw)
            ctx.line(w_ax, k, f"omega_{i + 1}", colour=MOTOR[i], label=f"motor {i + 1}",
                     lw=lw * 0.8, desired=actual is not None)  # fmt: skip
            if actual is not None:
                ctx.line(w_ax, k, actual[:, i], colour=MOTOR[i], label=None, lw=lw)
    tr0 = ctx.runs[0].trace
    f_ax.fill_between(tr0.time, 0.0, 1.0, where=saturated(tr0, lim["f_max"]), color=_SATURATED,
                      alpha=0.12, lw=0, transform=f_ax.get_xaxis_transform())  # fmt: skip
    dashes = (0, (4, 3))
    for y in (lim["F_min"], lim["F_max"]):
        F_ax.axhline(y, color=_LIMIT, lw=0.9, ls=dashes)
    for y in (0.0, lim["f_max"]):
        f_ax.axhline(y, color=_LIMIT, lw=0.9, ls=dashes)
    w_max = float(np.sqrt(lim["f_max"] / lim["k_f"]))
    w_ax.axhline(w_max, color=_LIMIT, lw=0.9, ls=dashes)
    limit = Line2D([], [], color=_LIMIT, lw=0.9, ls=dashes)
    limit_text = (
        f"limits F_min {lim['F_min']:.2f}, F_max {lim['F_max']:.2f}, f_max {lim['f_max']:.2f} N, "
        f"ω_max {w_max:.0f} rad/s"
    )
    F_ax.set_ylim(bottom=0.0, top=lim["F_max"] * 1.15)
    f_ax.set_ylim(-0.05 * lim["f_max"], lim["f_max"] * 1.18)
    tau_ax.set_ylabel("torque τ [N m]")
    F_ax.set_ylabel("thrust F [N]")
    f_ax.set_ylabel("rotor thrust f_i [N]")
    w_ax.set_ylabel("motor speed ω_i [rad/s]")
    w_ax.set_ylim(bottom=0.0, top=w_max * 1.12)
    ctx.decorate([tau_ax, F_ax, f_ax, w_ax], letters_on=[tau_ax])
    motors = [
        Line2D([], [], color=MOTOR[i], lw=MOTOR_WIDTHS[i], label=name)
        for i, name in enumerate(motor_names(ctx.runs[0].trace))
    ]
    signals = [
        _xyz("τ_x, τ_y, τ_z torque (37)"),
        Line2D([], [], color=SIGNAL["F"], lw=1.2, label="F total thrust (8)"),
        MultiHandle((limit,), limit_text),
        Patch(color=_SATURATED, alpha=0.25, label="a rotor command saturated (0 or f_max)"),
        *motors,
    ]
    if has_actual:
        signals += [
            Line2D([], [], color=_NORM, lw=0.9, ls=(0, (4, 2)), label="ω_i commanded (47)"),
            Line2D([], [], color=_NORM, lw=1.3, label="ω_i actual rotor (ESC start-up, lag)"),
        ]
    legend_above(fig, signals + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels), 2)
    return fig


def motor_names(trace: Trace) -> list[str]:
    """``"motor 1: rear left, CW"``... from the airframe the Trace was computed with.

    Body FLU: +x forward, +y left; spin +1 is counter-clockwise seen from above.
    """
    af: dict[str, Any] = trace.metadata.get("params", {}).get("airframe", {})
    default = Airframe()
    xy = af.get("motor_xy", default.motor_xy)
    spin = af.get("motor_spin", default.motor_spin)
    names = []
    for i, ((x, y), s) in enumerate(zip(xy, spin, strict=True)):
        where = " ".join(
            w for w in ("front" if x > 0 else "rear" if x < 0 else "", "left" if y > 0 else
                        "right" if y < 0 else "") if w
        )  # fmt: skip
        names.append(f"motor {i + 1}: {where or 'centre'}, {'CCW' if s > 0 else 'CW'}")
    return names
