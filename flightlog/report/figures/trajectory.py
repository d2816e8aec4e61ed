"""The 3-D trajectory of a closed-loop run, with the body axes drawn at intervals.

Takes a :class:`~flightlog.report.context.Trajectory` (``(N, 3)`` position in
ENU [m] and ``(N, 4)`` attitude quaternions, scalar first), as the plant's
truth gives it.  The body axes x/y/z (red/green/blue, as in every figure) are
drawn as short arrows at :data:`N_FRAMES` evenly spaced times; the ground
track is shown in grey beneath, and the events a/b/c are lettered on the path.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from flightlog.report.context import ReportContext, Run, Trajectory
from flightlog.report.decimate import envelope
from flightlog.report.style import COMPONENT, RUN_STYLES, event_handles, legend_above

FloatArray = npt.NDArray[np.float64]

N_FRAMES = 16
"""Body frames drawn along the path."""

PATH_POINTS = 4000
"""At most this many path points are drawn."""


def rotation_matrices(q: FloatArray) -> FloatArray:
    """``(N, 3, 3)`` rotation matrices (body to world) of ``(N, 4)`` unit quaternions ``wxyz``."""
    w, x, y, z = (q[:, i] for i in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1),
        ],
        axis=1,
    )


def trajectory_reason(ctx: ReportContext) -> str | None:
    """Why the 3-D trajectory is left out, or None when it is drawn."""
    if any(r.trajectory is not None for r in ctx.runs):
        return None
    return "no vehicle position: open-loop replay of a log without a position (truth) stream"


def _frame_indices(traj: Trajectory, n: int) -> npt.NDArray[np.int64]:
    """``n`` samples evenly spaced along the path's length (by time when it does not move)."""
    step = np.linalg.norm(np.diff(traj.position, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.nan_to_num(step))])
    if s[-1] <= 1e-6:
        return np.unique(np.linspace(0, len(traj.t) - 1, n).round().astype(np.int64))
    return np.unique(np.searchsorted(s, np.linspace(0.0, s[-1], n)).clip(0, len(s) - 1))


def _extent(trajs: list[Trajectory]) -> tuple[FloatArray, FloatArray]:
    """Lower and upper corner [m] of a box holding every path, at one scale on all axes.

    No axis is thinner than 40 % of the longest (no needle-thin box); the box
    reaches down to the ground (z = 0) when the path stays above it.
    """
    lo = np.min([np.nanmin(t.position, axis=0) for t in trajs], axis=0)
    hi = np.max([np.nanmax(t.position, axis=0) for t in trajs], axis=0)
    if lo[2] >= 0.0:
        lo[2] = 0.0
    size = np.maximum((hi - lo) * 1.08, 0.5)
    size = np.maximum(size, 0.4 * float(np.max(size)))
    centre = (lo + hi) / 2.0
    low, high = centre - size / 2.0, centre + size / 2.0
    if lo[2] == 0.0:  # keep the ground at the bottom of the box
        low[2], high[2] = 0.0, size[2]
    return low, high


ON_PATH = ("launch", "free_fall", "recovery", "crash", "contact", "landing")
"""Kinds of event lettered on the path (resets, anomalies and log messages are not)."""

POINTS = {
    "release": ("^", "#1a9850", "release (hand lets go)"),
    "impact": ("X", "#b2182b", "impact: crash"),
    "landing": ("s", "#4d4d4d", "landing"),
}
"""Marker, colour and legend text of the points drawn on the path."""


def trajectory_caption(ctx: ReportContext) -> str:
    """Where this report's path comes from, and what is marked on it."""
    marks = (
        "Body axes x (red), y (green) and z (blue) at even intervals along the path, the ground "
        "track in grey, the events lettered, and the release (▲), a crash impact (✕) and the "
        "landing (■) where they happen."
    )
    runs = [r for r in ctx.runs if r.trajectory is not None]
    if not runs:
        return "3-D path of the vehicle. " + marks
    open_loop = [r for r in runs if r.trace.metadata.get("mode") == "open-loop"]
    if not open_loop:
        return "Position of the simulated vehicle (the plant's truth in this closed-loop run). " + (
            marks
        )
    return (
        "Position recorded in the log's truth stream: the path the simulation that wrote the log "
        "flew, with the controller that flew it then. This open-loop replay only fed the "
        "logged samples to the controller; its commands did not move the vehicle, so the path is "
        "not what the replayed settings would do (replay with --closed-loop for that). " + marks
    )


def _point_time(run: Run, kind: str) -> float | None:
    """Time [s] of a path point (release, crash impact, landing), when the run knows it."""
    g = run.trace.events.ground
    if g is None:
        return None
    if kind == "release":
        return g.t_release
    if kind == "impact":
        return (g.t_crash if g.t_crash is not None else g.t_contact) if g.crashed else None
    return g.t_landed if g.landed else None


def _mark_path(ax: Any, ctx: ReportContext, k: int, traj: Trajectory, arrow: float) -> None:
    """Event letters and the release / impact / landing points on run ``k``'s path."""
    for m in (m for m in ctx.marks if m.run == k and m.kind in ON_PATH):
        if traj.t[0] <= m.t <= traj.t[-1]:
            x, y, z = (np.interp(m.t, traj.t, traj.position[:, i]) for i in range(3))
            ax.scatter([x], [y], [z], color=m.colour, s=22, depthshade=False)
            ax.text(x, y, z + 0.35 * arrow, m.letter, color=m.colour, fontweight="bold")
    for kind, (marker, colour, _) in POINTS.items():
        t = _point_time(ctx.runs[k], kind)
        if t is None or not traj.t[0] <= t <= traj.t[-1]:
            continue
        x, y, z = (np.interp(t, traj.t, traj.position[:, i]) for i in range(3))
        ax.scatter([x], [y], [z], color=colour, marker=marker, s=90, depthshade=False,
                   edgecolors="white", linewidths=0.6, zorder=5)  # fmt: skip


def trajectory(ctx: ReportContext) -> Figure:
    """3-D path of each run with body axes at intervals, ground track and events."""
    fig = Figure(figsize=(9.0, 7.6), layout="constrained")
    ax: Any = fig.add_subplot(projection="3d")
    trajs = [(k, r.trajectory) for k, r in enumerate(ctx.runs) if r.trajectory is not None]
    low, high = _extent([t for _, t in trajs])
    arrow = 0.06 * float(np.max(high - low)) + 0.05
    ground = low[2]
    handles: list[Any] = []
    for k, traj in trajs:
        idx = np.arange(len(traj.t))
        _, keep = envelope(idx.astype(np.float64), idx.astype(np.float64), PATH_POINTS // 2)
        sel = keep.astype(np.int64)
        p = traj.position[sel]
        ls = RUN_STYLES[k]
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color="#303030", ls=ls, lw=1.4)
        ax.plot(p[:, 0], p[:, 1], np.full(len(p), ground), color="#b0b0b0", ls=ls, lw=1.0)
        fi = _frame_indices(traj, N_FRAMES)
        R = rotation_matrices(traj.attitude[fi])
        for axis, c in enumerate("xyz"):
            d = R[:, :, axis] * arrow
            pos = traj.position[fi]
            ax.quiver(
                pos[:, 0],
                pos[:, 1],
                pos[:, 2],
                d[:, 0],
                d[:, 1],
                d[:, 2],
                color=COMPONENT[c],
                lw=1.3,
                arrow_length_ratio=0.25,
            )
        _mark_path(ax, ctx, k, traj, arrow)
        label = "path" if not ctx.compare else f"path [{ctx.runs[k].label}]"
        handles.append(Line2D([], [], color="#303030", ls=ls, lw=1.4, label=label))
    handles.append(Line2D([], [], color="#b0b0b0", lw=1.0, label="ground track"))
    handles += [Line2D([], [], color=COMPONENT[c], lw=1.3, label=f"body {c} axis") for c in "xyz"]
    shown = [m for m in ctx.marks if m.kind in ON_PATH]
    handles += event_handles(shown, ctx.labels)[1:]  # the letters (no shading here)
    handles += [
        Line2D([], [], color=c, marker=mk, ls="", ms=8, label=text)
        for kind, (mk, c, text) in POINTS.items()
        if any(_point_time(r, kind) is not None for r in ctx.runs)
    ]
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(high - low))
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    legend_above(fig, handles, ncols=3)
    return fig
