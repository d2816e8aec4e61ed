"""Attitude figures: references (Figs. 7-9), q against q_d (10-13, 17-20), Euler (14, 21-23).

Quaternions are scalar first; components are coloured w grey, x red, y green,
z blue in every figure.  The measured attitude ``q`` is solid in the component
colour, the desired ``q_d`` (32) black dashed.  Euler angles (ZYX, degrees,
plots only) come from :func:`controller.quaternion.euler_zyx_array`, wrapped
to (-180, 180] on the left and unwrapped on the right, where the paper's
"discontinuities" (Figs. 14, 23) disappear.

Two honest-drawing rules (``q`` and ``-q`` are the same attitude, and so are
angles 360 deg apart): in the attitude figure ``q_d`` is drawn in ``q``'s
hemisphere (:func:`same_hemisphere`), so a sign flip of the reference does not
look like a 2 q_w error; in the unwrapped Euler panels the roll and yaw of
``q_d`` are drawn within about 180 deg of ``q``'s (:func:`near_angle`), so the
gap between the two curves is the real error, never a false 360 deg offset.  The
references figure keeps the controller's own signs.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator, MultipleLocator

from flightlog.report.context import ReportContext
from flightlog.report.style import (
    COMPONENT,
    SIGNAL,
    MultiHandle,
    event_handles,
    legend_above,
    run_handles,
)

FloatArray = npt.NDArray[np.float64]

_SUB = {"w": "₀", "x": "₁", "y": "₂", "z": "₃"}
_REFERENCES = (
    ("q_r", "recovery q_r (30)"),
    ("q_j", "user q_j (31)"),
    ("q_d", "desired q_d (32)"),
)
_EULER = (("roll", "x"), ("pitch", "y"), ("yaw", "z"))


def _finish(
    ctx: ReportContext, fig: Figure, axes: list[Axes], extra: list[Any], ncols: int
) -> None:
    """Time axes, event lines (letters on the first axis) and the legend above."""
    ctx.decorate(axes, letters_on=axes[:1])
    handles = extra + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels)
    legend_above(fig, handles, ncols=ncols)


def _component_handle(label: str, comps: str = "wxyz") -> Any:
    """Legend entry: the component colours side by side, one label."""
    return MultiHandle(tuple(Line2D([], [], color=COMPONENT[c], lw=1.4) for c in comps), label)


def _desired_label(ctx: ReportContext, run: int, what: str = "q_d desired (32)") -> str:
    return f"{what} [{ctx.labels[run]}]" if ctx.compare else what


def _desired_handles(ctx: ReportContext, what: str = "q_d desired (32)") -> list[Any]:
    """Legend lines for q_d: dashed for run A, dotted for run B when comparing."""
    styles = ("--", ":")[: 2 if ctx.compare else 1]
    return [
        Line2D([], [], color=SIGNAL["desired"], ls=ls, lw=1.1, label=_desired_label(ctx, k, what))
        for k, ls in enumerate(styles)
    ]


def _unit_axis(ax: Axes) -> None:
    ax.set_ylim(-1.08, 1.08)
    ax.set_yticks([-1.0, -0.5, 0.0, 0.5, 1.0])


def references(ctx: ReportContext) -> Figure:
    """Figs. 7-9: the components of q_r, q_j and their blend q_d."""
    fig = Figure(figsize=(10.0, 7.4), layout="constrained")
    axes = list(fig.subplots(3, 1, sharex=True))
    for ax, (prefix, title) in zip(axes, _REFERENCES, strict=True):
        names = [f"{prefix}_{c}" for c in "wxyz"]
        runs = range(1) if ctx.same_signal(names) else range(len(ctx.runs))
        for k in runs:
            for c in "wxyz":
                ctx.line(ax, k, f"{prefix}_{c}", colour=COMPONENT[c], lw=1.1)
        _unit_axis(ax)
        ax.set_ylabel(f"{prefix} [-]")
        ax.set_title(title, loc="left", fontsize=10.5)
    comps = [Line2D([], [], color=COMPONENT[c], label=f"{c} (q{_SUB[c]})") for c in "wxyz"]
    _finish(ctx, fig, axes, comps, ncols=4)
    return fig


def same_hemisphere(q_d: FloatArray, q: FloatArray) -> FloatArray:
    """``q_d`` ``(N, 4)`` with each row's sign chosen so that its dot product with ``q`` is >= 0."""
    sign = np.where(np.sum(q_d * q, axis=1) < 0.0, -1.0, 1.0)
    flipped: FloatArray = q_d * sign[:, None]
    return flipped


TURN_HYSTERESIS = 30.0
"""[deg] :func:`near_angle` moves ``q_d``'s angle by a turn only when it is this much past
half a turn from ``q``'s, so that an error near 180 deg does not flicker between sides."""


def near_angle(angle: FloatArray, ref: FloatArray) -> FloatArray:
    """``angle`` [deg] moved by whole turns to stay within about 180 deg of ``ref``.

    The turn count changes only when the gap passes 180 + :data:`TURN_HYSTERESIS`
    deg (then it jumps to the nearest), so the curve stays continuous wherever the
    error stays below that.
    """
    d = ref - angle
    if not len(d):
        return angle
    nearest = np.round(np.nan_to_num(d) / 360.0)
    turns = np.empty_like(nearest)
    i, cur = 0, nearest[0]
    limit = 180.0 + TURN_HYSTERESIS
    while i < len(d):  # one pass per change of the turn count (a few per log)
        off = np.flatnonzero(np.abs(d[i:] - 360.0 * cur) > limit)
        j = len(d) if not len(off) else i + int(off[0])
        turns[i:j] = cur
        if j < len(d):
            cur = nearest[j]
        i = j
    near: FloatArray = angle + 360.0 * turns
    return near


def attitude(ctx: ReportContext) -> Figure:
    """Figs. 10-13 and 17-20: each component of the attitude q against the desired q_d."""
    fig = Figure(figsize=(10.0, 8.2), layout="constrained")
    axes = list(fig.subplots(4, 1, sharex=True))
    q_runs = range(1) if ctx.same_signal([f"q_{c}" for c in "wxyz"]) else range(len(ctx.runs))
    q_d = [same_hemisphere(ctx.quaternion(k, "q_d"), ctx.quaternion(k, "q")) for k in ctx.indices]
    for i, (ax, c) in enumerate(zip(axes, "wxyz", strict=True)):
        for k in q_runs:
            ctx.line(ax, k, f"q_{c}", colour=COMPONENT[c], lw=1.4)
        for k in ctx.indices:
            ctx.line(ax, k, q_d[k][:, i], colour=SIGNAL["desired"], desired=True, lw=1.1)
        _unit_axis(ax)
        axis = "scalar part" if c == "w" else f"{c} axis"
        ax.set_ylabel(f"q{_SUB[c]} ({axis}) [-]", color=COMPONENT[c])
    extra = [
        _component_handle("q attitude"),
        *_desired_handles(ctx, "q_d desired (32), sign nearest q"),
    ]
    _finish(ctx, fig, axes, extra, ncols=3)
    return fig


def _angle_ticks(ax: Axes, wrapped: bool, pitch: bool) -> None:
    if wrapped:
        lim = 90.0 if pitch else 180.0
        ax.set_ylim(-lim * 1.08, lim * 1.08)
        ax.yaxis.set_major_locator(MultipleLocator(45.0 if pitch else 90.0))
        return
    lo, hi = ax.get_ylim()
    if hi - lo < 180.0:  # a flat angle: show it on a readable scale
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 100.0, mid + 100.0
        ax.set_ylim(lo, hi)
    if hi - lo > 1080.0:
        ax.yaxis.set_major_locator(MaxNLocator(nbins=6, steps=[3.6, 7.2, 10]))
    elif hi - lo > 360.0:
        ax.yaxis.set_major_locator(MultipleLocator(180.0))
    else:
        ax.yaxis.set_major_locator(MultipleLocator(90.0 if hi - lo > 180.0 else 45.0))


def _euler_series(
    ctx: ReportContext, unwrap: bool, wrapped: dict[tuple[int, str], FloatArray]
) -> list[tuple[int, bool, FloatArray]]:
    """``(run, desired, (N, 3) angles [deg])`` for q of each run drawn and q_d of every run.

    ``wrapped`` keeps the wrapped angles of each ``(run, prefix)`` between the two
    calls (the unwrapped ones are those with roll and yaw unwrapped, as in
    :func:`~controller.quaternion.euler_zyx_array`), so each series is converted once.
    """

    def angles(k: int, prefix: str) -> FloatArray:
        if (k, prefix) not in wrapped:
            wrapped[(k, prefix)] = np.degrees(ctx.euler(k, prefix))
        ang = wrapped[(k, prefix)]
        if not unwrap or len(ang) < 2:
            return ang
        ang = ang.copy()
        for col in (0, 2):
            ang[:, col] = np.unwrap(ang[:, col], period=360.0)
        return ang

    q_runs = range(1) if ctx.same_signal([f"q_{c}" for c in "wxyz"]) else ctx.indices
    series: list[tuple[int, bool, FloatArray]] = []
    own: dict[int, FloatArray] = {}
    for k in ctx.indices:
        own[k] = angles(k, "q")
        if k in q_runs:
            series.append((k, False, own[k]))
    for k in ctx.indices:
        ang = angles(k, "q_d")
        if unwrap:  # roll and yaw of q_d within half a turn of q's: no false 360 deg
            for col in (0, 2):
                ang[:, col] = near_angle(ang[:, col], own[k][:, col])
        series.append((k, True, ang))
    return series


def euler(ctx: ReportContext) -> Figure:
    """Figs. 14 and 21-23: roll, pitch, yaw of q (and q_d), wrapped and unwrapped [deg]."""
    fig = Figure(figsize=(12.0, 7.6), layout="constrained")
    grid = fig.subplots(3, 2, sharex=True)
    wrapped: dict[tuple[int, str], FloatArray] = {}
    for col, unwrap in enumerate((False, True)):
        series = _euler_series(ctx, unwrap, wrapped)
        for row, (name, c) in enumerate(_EULER):
            ax = grid[row, col]
            for k, desired, ang in series:
                colour = SIGNAL["desired"] if desired else COMPONENT[c]
                ctx.line(
                    ax, k, ang[:, row], colour=colour, desired=desired, lw=1.1 if desired else 1.4
                )
            _angle_ticks(ax, wrapped=not unwrap, pitch=name == "pitch")
            ax.set_ylabel(f"{name} ({c} axis) [°]", color=COMPONENT[c])
    grid[0, 0].set_title(
        "wrapped: roll, yaw in (−180°, 180°], pitch in [−90°, 90°]", loc="left", fontsize=10.5
    )
    grid[0, 1].set_title(
        "unwrapped: roll and yaw continuous (q_d within 180° of q)", loc="left", fontsize=10.5
    )
    extra = [
        _component_handle("from attitude q (ZYX)", "xyz"),
        *_desired_handles(ctx, "from desired q_d"),
    ]
    axes = [grid[r, c] for r in range(3) for c in range(2)]
    ctx.decorate(axes, letters_on=[grid[0, 0], grid[0, 1]])
    legend_above(
        fig, extra + run_handles(ctx.labels) + event_handles(ctx.marks, ctx.labels), ncols=4
    )
    return fig
