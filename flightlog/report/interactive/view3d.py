"""The 3-D trajectory section of the interactive page: data for the canvas view.

The view itself is :data:`flightlog.report.interactive.js.VIEW3D_SCRIPT`; this
module gives it each run's path (ENU [m], at most :data:`PATH_POINTS` points,
extremes kept), its body axes at :data:`~flightlog.report.figures.trajectory.N_FRAMES`
points along the path (the same as the figure), the event marks on the path,
and the box, the same as the figure's (:func:`fig_trajectory._extent`).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from flightlog.report.context import ReportContext
from flightlog.report.decimate import envelope
from flightlog.report.figures import trajectory as fig_trajectory
from flightlog.report.style import COMPONENT

PATH_POINTS = 4000
"""At most this many points of each path are drawn."""


def _grid_step(size: float) -> float:
    """A round ground-grid spacing [m] giving about 5-10 lines over ``size``."""
    raw = max(size, 1e-3) / 8.0
    p = 10.0 ** np.floor(np.log10(raw))
    return float(next(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p >= raw))


def payload(ctx: ReportContext) -> dict[str, Any] | None:
    """What the canvas view draws, or None when no run has a position."""
    trajs = [(k, r.trajectory) for k, r in enumerate(ctx.runs) if r.trajectory is not None]
    if not trajs:
        return None
    low, high = fig_trajectory._extent([t for _, t in trajs])
    runs = []
    for k, traj in trajs:
        idx = np.arange(len(traj.t), dtype=np.float64)
        _, keep = envelope(idx, idx, PATH_POINTS // 2)
        sel = np.unique(keep.astype(np.int64))
        p = traj.position[sel]
        fi = fig_trajectory._frame_indices(traj, fig_trajectory.N_FRAMES)
        R = fig_trajectory.rotation_matrices(traj.attitude[fi])
        frames = [
            {
                "t": float(traj.t[i]),
                "p": traj.position[i].round(4).tolist(),
                "R": R[j].ravel().round(4).tolist(),
            }
            for j, i in enumerate(fi)
        ]
        marks = [
            {
                "t": m.t,
                "letter": m.letter,
                "colour": m.colour,
                "p": traj.at(np.array([m.t]))[0].round(4).tolist(),
            }
            for m in ctx.marks
            if m.run == k and traj.t[0] <= m.t <= traj.t[-1]
        ]
        runs.append(
            {
                "t": traj.t[sel].round(5).tolist(),
                "x": p[:, 0].round(4).tolist(),
                "y": p[:, 1].round(4).tolist(),
                "z": p[:, 2].round(4).tolist(),
                "frames": frames,
                "marks": marks,
                "dash": [] if k == 0 else [6, 4],
            }
        )
    size = float(np.max(high - low))
    return {
        "low": low.tolist(),
        "high": high.tolist(),
        "grid": _grid_step(size),
        "arrow": 0.06 * size + 0.05,
        "axis": [COMPONENT[c] for c in "xyz"],
        "runs": runs,
    }


def view3d_html(ctx: ReportContext) -> str:
    """The section: heading, canvas and its data (nothing when no run has a position)."""
    data = payload(ctx)
    if data is None:
        return ""
    text = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (
        "<h2 id='trajectory'>3-D trajectory with body axes</h2>"
        "<p class='caption'>Position of the vehicle (closed loop: the plant's truth), ground track "
        "in grey, body axes x (red), y (green), z (blue) at intervals along the path, events "
        "lettered. Drag to turn, wheel to zoom, double-click to reset; the part of the path in the "
        "plots' time range is drawn bold, with its body axes.</p>"
        "<canvas id='fl-traj' width='900' height='560'></canvas>"
        f"<script type='application/json' id='fl-traj-data'>{text}</script>"
    )
