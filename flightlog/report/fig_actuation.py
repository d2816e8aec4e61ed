"""Altitude (Fig. 15), rates and attitude error, and actuation figures.

* :func:`altitude`: measured altitude ``z`` with the reference ``z_d`` of
  (49)-(51), and the vertical speed (Fig. 15).  Left out (with a note in the
  report) when the log has no altitude.
* :func:`rates_error`: gyro body rates and the attitude error
  ``2 ln(q_d* (x) q)`` that drives (37), in degrees (per second).
* :func:`actuation`: torque (37) [N m], thrust (8) [N] with its limits, rotor
  thrusts (42) [N] with 0 and ``f_max``, motor speeds (47) [rad/s].
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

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
DEG = 180.0 / np.pi


def _legend(ctx: ReportContext, fig: Figure, axes: list[Axes], ncols: int) -> None:
    """Figure legend: the labelled lines of ``axes`` once each, runs, events."""
    handles: list[Any] = []
    seen: set[str] = set()
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in seen and isinstance(h, Line2D):  # run A's line: solid or dashed
                seen.add(lab)
                handles.append(h)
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


def altitude(ctx: ReportContext) -> Figure:
    """Fig. 15: altitude z with its reference z_d, and vertical speed."""
    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    for k in range(len(ctx.runs)):
        ctx.line(top, k, "z", colour=SIGNAL["z"], label="z altitude", lw=1.4)
        ctx.line(top, k, "z_d", colour=SIGNAL["z_d"], label="z_d reference (51)", desired=True)
        ctx.line(bottom, k, "z_dot", colour=SIGNAL["z_dot"], label="ż vertical speed", lw=1.3)
    top.set_ylabel("altitude [m]")
    bottom.set_ylabel("vertical speed [m/s]")
    bottom.axhline(0.0, color=_LIMIT, lw=0.8)
    ctx.decorate([top, bottom], letters_on=[top])
    _legend(ctx, fig, [top, bottom], ncols=3)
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
    for k in range(len(ctx.runs)):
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
    top.set_ylabel("body rate Ω [°/s]")
    bottom.set_ylabel("error 2 ln(q_d* ⊗ q) [°]")
    ctx.decorate([top, bottom], letters_on=[top])
    signals = [_xyz("Ω_x, Ω_y, Ω_z body rates (gyro)"), _xyz("e_x, e_y, e_z attitude error")]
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
        "weight": mass * G,
    }


def actuation(ctx: ReportContext) -> Figure:
    """Torque, total thrust, rotor thrusts and motor speeds."""
    fig = Figure(figsize=(10.0, 9.4), layout="constrained")
    tau_ax, F_ax, f_ax, w_ax = fig.subplots(4, 1, sharex=True)
    for k in range(len(ctx.runs)):
        for c in "xyz":
            ctx.line(tau_ax, k, f"tau_{c}", colour=COMPONENT[c], label=f"τ_{c}", lw=1.0)
        ctx.line(F_ax, k, "F", colour=SIGNAL["F"], label="F total thrust (8)", lw=1.2)
        for i in range(4):
            lw = MOTOR_WIDTHS[i]
            ctx.line(f_ax, k, f"f_{i + 1}", colour=MOTOR[i], label=f"motor {i + 1}", lw=lw)
            ctx.line(w_ax, k, f"omega_{i + 1}", colour=MOTOR[i], label=f"motor {i + 1}", lw=lw)
    lim = limits(ctx.runs[0].trace)
    dashes = (0, (4, 3))
    for y in (lim["F_min"], lim["F_max"]):
        F_ax.axhline(y, color=_LIMIT, lw=0.9, ls=dashes)
    for y in (0.0, lim["f_max"]):
        f_ax.axhline(y, color=_LIMIT, lw=0.9, ls=dashes)
    limit = Line2D([], [], color=_LIMIT, lw=0.9, ls=dashes)
    limit_text = (
        f"limits F_min {lim['F_min']:.2f}, F_max {lim['F_max']:.2f}, f_max {lim['f_max']:.2f} N"
    )
    F_ax.set_ylim(bottom=0.0, top=lim["F_max"] * 1.15)
    f_ax.set_ylim(-0.05 * lim["f_max"], lim["f_max"] * 1.18)
    tau_ax.set_ylabel("torque τ [N m]")
    F_ax.set_ylabel("thrust F [N]")
    f_ax.set_ylabel("rotor thrust f_i [N]")
    w_ax.set_ylabel("motor speed ω_i [rad/s]")
    w_ax.set_ylim(bottom=0.0)
    ctx.decorate([tau_ax, F_ax, f_ax, w_ax], letters_on=[tau_ax])
    motors = MultiHandle(
        tuple(Line2D([], [], color=MOTOR[i], lw=MOTOR_WIDTHS[i]) for i in range(4)),
        "motors 1, 2, 3, 4",
    )
    signals = [
        _xyz("τ_x, τ_y, τ_z torque (37)"),
        Line2D([], [], color=SIGNAL["F"], lw=1.2, label="F total thrust (8)"),
        motors,
        MultiHandle((limit,), limit_text),
    ]
    legend_above(fig, signals + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels), 3)
    return fig
