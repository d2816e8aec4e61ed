"""Launch and free-fall detection figures: Figs. 5, 6 and 16 of the paper.

* :func:`acceleration`: the accelerometer norm with the free-fall threshold
  ``alpha_a`` (35) and the launch threshold ``alpha_mu`` (46) (Fig. 5).
* :func:`switching`: gamma_mu, gamma_a and gamma_R with the events a/b/c
  (Figs. 6, 16), and below them the handover conditions gamma_theta (38) and
  gamma_Omega (39).
* :func:`free_fall_zoom`: both of the above around the first free fall, so a
  0.4 s fall stays visible in a 90 s log.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from controller import Trace
from controller.params import G, Gains
from flightlog.report.context import ReportContext
from flightlog.report.metrics import first_fall_after
from flightlog.report.style import (
    FIGSIZE_WIDE,
    SIGNAL,
    event_handles,
    legend_above,
    run_handles,
)

ZOOM_MARGIN = 0.8
"""Time shown before and after the zoomed event window [s]."""


def thresholds(trace: Trace) -> tuple[float, float]:
    """``(alpha_a, alpha_mu)`` [m/s^2] the Trace was computed with (Table I when unknown)."""
    gains: dict[str, Any] = trace.metadata.get("params", {}).get("gains", {})
    default = Gains()
    return (
        float(gains.get("alpha_a", default.alpha_a)),
        float(gains.get("alpha_mu", default.alpha_mu)),
    )


SPARSE_SAMPLES = 400
"""A zoomed window with fewer samples than this shows each sample as a dot."""


def _sample_markers(trace: Trace, span: tuple[float, float] | None) -> dict[str, Any]:
    """Dots at the samples when a zoomed window holds few of them (a 50 Hz IMU, say)."""
    if span is None:
        return {}
    t = trace.time
    n = int(np.count_nonzero((t >= span[0]) & (t <= span[1])))
    return {"marker": ".", "ms": 4.0} if n < SPARSE_SAMPLES else {}


def _in_g(x: float) -> str:
    return f"{x / G:.3g} g"


def _acc_panel(ctx: ReportContext, ax: Axes, span: tuple[float, float] | None) -> list[Any]:
    """Draw |a| and its thresholds on ``ax``; return the threshold legend handles."""
    for k, run in enumerate(ctx.runs):
        ctx.line(
            ax,
            k,
            "acc_norm",
            colour=SIGNAL["acc_norm"],
            label="‖a‖",
            lw=1.0,
            span=span,
            **_sample_markers(run.trace, span),
        )
    values = [thresholds(run.trace) for run in ctx.runs]
    handles: list[Any] = []
    for i, (name, colour, meaning) in enumerate(
        (("α_a", SIGNAL["gamma_a"], "free fall below"), ("α_μ", SIGNAL["gamma_mu"], "launch above"))
    ):
        distinct = list(dict.fromkeys(v[i] for v in values))
        for k, run in enumerate(ctx.runs):
            x = values[k][i]
            if k > 0 and x == values[0][i]:
                continue  # the same threshold: drawn once
            ls = (0, (5, 3)) if k == 0 else (0, (1, 2))
            ax.axhline(x, color=colour, lw=1.1, ls=ls)
            suffix = f" [{run.label}]" if len(distinct) > 1 else ""
            label = f"{name} = {x:.3g} m/s² ({_in_g(x)}): {meaning}{suffix}"
            handles.append(Line2D([], [], color=colour, ls=ls, label=label))
    ax.set_ylabel("specific force ‖a‖ [m/s²]")
    ax.set_ylim(bottom=0.0)
    return handles


def _gamma_panels(
    ctx: ReportContext, top: Axes, bottom: Axes | None, span: tuple[float, float] | None
) -> None:
    for k, run in enumerate(ctx.runs):
        tr = run.trace
        ctx.line(top, k, "gamma_mu", colour=SIGNAL["gamma_mu"], label="γ_μ motors (46)", span=span)
        ctx.line(
            top,
            k,
            "gamma_a",
            colour=SIGNAL["gamma_a"],
            label="γ_a free fall (35)",
            span=span,
            **_sample_markers(tr, span),
        )
        ctx.line(
            top,
            k,
            "gamma_R",
            colour=SIGNAL["gamma_R"],
            label="γ_R handover (40)",
            span=span,
            lw=1.6,
        )
        if bottom is not None:
            ctx.line(
                bottom,
                k,
                "gamma_theta",
                colour=SIGNAL["gamma_theta"],
                label="γ_θ attitude near level (38)",
                span=span,
            )
            ctx.line(
                bottom,
                k,
                "gamma_Omega",
                colour=SIGNAL["gamma_Omega"],
                label="γ_Ω rates low (39)",
                span=span,
            )
    for ax in (top, bottom):
        if ax is not None:
            ax.set_ylim(-0.05, 1.08)
            ax.set_yticks([0.0, 0.5, 1.0])
    top.set_ylabel("switch [-]")
    if bottom is not None:
        bottom.set_ylabel("condition [-]")


def _legend_handles(
    ctx: ReportContext,
    axes: Sequence[Axes],
    extra: Sequence[Any] = (),
    span: tuple[float, float] | None = None,
) -> list[Any]:
    """Signal entries of ``axes`` (deduplicated), ``extra``, run styles, then events."""
    handles: list[Any] = []
    labels: set[str] = set()
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in labels:
                labels.add(lab)
                handles.append(h)
    marks = ctx.marks if span is None else [m for m in ctx.marks if span[0] <= m.t <= span[1]]
    return handles + list(extra) + run_handles(ctx.labels) + event_handles(marks, ctx.labels)


def acceleration(ctx: ReportContext) -> Figure:
    """Fig. 5: accelerometer norm and the detection thresholds over the whole log."""
    w, h = FIGSIZE_WIDE
    fig = Figure(figsize=(w, h + (1.0 if ctx.compare else 0.0)), layout="constrained")
    ax = fig.add_subplot()
    handles = _acc_panel(ctx, ax, None)
    ctx.decorate([ax], letters_on=[ax])
    legend_above(fig, _legend_handles(ctx, [ax], handles), ncols=2)
    return fig


def switching(ctx: ReportContext) -> Figure:
    """Figs. 6 and 16: the switching terms with the events a/b/c, and the handover conditions."""
    fig = Figure(figsize=(10.0, 5.6), layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=(3, 2))
    _gamma_panels(ctx, top, bottom, None)
    ctx.decorate([top, bottom], letters_on=[top])
    legend_above(fig, _legend_handles(ctx, [top, bottom]), ncols=3)
    return fig


def focus_window(trace: Trace) -> tuple[float, float] | None:
    """The time window [s] of the first deployment's free fall, or None without one.

    The first free fall (:data:`controller.MIN_FREE_FALL` or longer) that starts
    after the first launch (else the longest), widened to include a launch up to
    3 s before it and a recovery up to 3 s after it.
    """
    ev = trace.events
    if not ev.free_falls:
        return None
    first = first_fall_after(trace, ev.t_launch)
    a, b = first if first is not None else max(ev.free_falls, key=lambda iv: iv[1] - iv[0])
    lo, hi = a, b
    launches = [t for t in ev.launches if a - 3.0 <= t <= a]
    if launches:
        lo = launches[-1]
    recoveries = [t for t in ev.recoveries if b <= t <= b + 3.0]
    if recoveries:
        hi = recoveries[0]
    return lo - ZOOM_MARGIN, hi + ZOOM_MARGIN


def zoom_span(ctx: ReportContext) -> tuple[float, float] | None:
    """The zoom window of the report: around run A's first free fall (run B's if A has none)."""
    for run in ctx.runs:
        w = focus_window(run.trace)
        if w is not None:
            return max(w[0], ctx.t0), min(w[1], ctx.t1)
    return None


def zoom_caption(ctx: ReportContext) -> str:
    """What the zoom shows for this report: its window, and the events outside it."""
    base = (
        "Acceleration and switching terms around the first free fall, so that a drop of a few "
        "tenths of a second is readable in a long log."
    )
    span = zoom_span(ctx)
    run = next((r for r in ctx.runs if focus_window(r.trace) is not None), None)
    if span is None or run is None:
        return base
    ev = run.trace.events
    fall = first_fall_after(run.trace, ev.t_launch) or max(ev.free_falls, key=lambda f: f[1] - f[0])
    who = f" of {run.label}" if ctx.compare else ""
    parts = [
        f"Zoom on {span[0]:.2f}-{span[1]:.2f} s: the first free fall{who} after the launch, "
        f"{fall[0]:.2f}-{fall[1]:.2f} s ({fall[1] - fall[0]:.2f} s)."
    ]
    before = [t for t in ev.launches if t <= fall[0]]
    if before and before[-1] < span[0]:
        parts.append(
            f"Its launch (γ_μ ≥ 0.5 at {before[-1]:.2f} s) lies {fall[0] - before[-1]:.2f} s "
            "earlier, outside the window, so γ_μ is already high here."
        )
    elif before:
        parts.append(f"From the launch ({before[-1]:.2f} s).")
    handed = [t for t in ev.recoveries if t <= fall[0]]
    if handed:
        parts.append(
            f"γ_R had already reached 0.5 at {handed[-1]:.2f} s, before this drop: the "
            "controller would not run a recovery in it (see the anomalies under Events)."
        )
    after = [t for t in ev.recoveries if t >= fall[1]]
    if after and after[0] <= span[1]:
        parts.append(f"To the recovery (γ_R ≥ 0.5 at {after[0]:.2f} s).")
    elif not handed:
        parts.append(
            "No recovery follows within the window."
            if not after
            else f"The recovery comes later, at {after[0]:.2f} s."
        )
    return " ".join(parts)


def zoom_reason(ctx: ReportContext) -> str | None:
    """Why the zoomed figure is left out, or None when it is drawn."""
    span = zoom_span(ctx)
    if span is None:
        return "no free fall (γ_a < 0.5) was detected, so there is nothing to zoom on"
    if span[1] - span[0] > 0.6 * (ctx.t1 - ctx.t0):
        return "the free fall already fills most of the full-length figures"
    return None


def free_fall_zoom(ctx: ReportContext) -> Figure:
    """Acceleration and switching terms around the first free fall (zoomed Figs. 5 and 16)."""
    span = zoom_span(ctx)
    assert span is not None
    fig = Figure(figsize=(10.0, 6.2), layout="constrained")
    acc, gam = fig.subplots(2, 1, sharex=True, height_ratios=(1, 1))
    handles = _acc_panel(ctx, acc, span)
    _gamma_panels(ctx, gam, None, span)
    ctx.decorate([acc, gam], letters_on=[acc], span=span)
    for k, run in enumerate(ctx.runs):
        _mark_durations(acc, run.trace, span, 0.72 - 0.1 * k)
    legend_above(fig, _legend_handles(ctx, [acc, gam], handles, span), ncols=3)
    return fig


def _mark_durations(ax: Axes, trace: Trace, span: tuple[float, float], y: float) -> None:
    """Arrow and duration [s] over each clearly visible free fall in ``span`` (at height ``y``)."""
    for a, b in trace.events.free_falls:
        if not (span[0] <= a and b <= span[1] and b - a >= 0.02 * (span[1] - span[0])):
            continue
        ax.annotate(
            "",
            xy=(a, y),
            xytext=(b, y),
            xycoords=("data", "axes fraction"),
            arrowprops={"arrowstyle": "<->", "color": SIGNAL["gamma_a"], "lw": 1.0},
        )
        ax.text(
            (a + b) / 2,
            y + 0.02,
            f"free fall {b - a:.2f} s",
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            color=SIGNAL["gamma_a"],
            fontsize=9.5,
        )
