"""Drawing a whole report into a directory, atomically.

:data:`FIGURES` lists the figure set in the paper's order; each entry draws
from a :class:`~flightlog.report.context.ReportContext` and may decline with a
reason (no altitude, no position), which the page shows as a note.
:func:`write_report` renders every figure as PNG and SVG, writes
``index.html`` and ``metrics.json`` into a temporary directory beside the
target and renames it into place only when everything succeeded
(:func:`flightlog.fileio.atomic_dir`): an interrupted or failed run leaves no
half-written report, and an existing non-empty directory is refused unless
``force``.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import matplotlib
from matplotlib.figure import Figure

from flightlog.fileio import atomic_dir
from flightlog.report import fig_actuation, fig_attitude, fig_switching, fig_trajectory
from flightlog.report.context import ReportContext, Run
from flightlog.report.html import FigureEntry, render_html
from flightlog.report.metrics import metrics_dict, run_metrics
from flightlog.report.style import RC, save_figure

FORMATS = ("png", "svg")
"""Files written per figure."""


def _always(_: ReportContext) -> str | None:
    return None


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the report: file stem, heading, caption, how to draw it, when to skip it."""

    name: str
    title: str
    caption: str
    draw: Callable[[ReportContext], Figure]
    skip: Callable[[ReportContext], str | None] = _always


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "acceleration",
        "Acceleration profile and detection thresholds (Fig. 5)",
        "Norm of the accelerometer's specific force with the free-fall threshold α_a of (35) "
        "and the launch threshold α_μ of (46). Shaded: free-fall intervals (γ_a < 0.5). "
        "Letters: a tossing detected (γ_μ ≥ 0.5), b free fall detected, c recovery achieved "
        "(γ_R ≥ 0.5).",
        fig_switching.acceleration,
    ),
    FigureSpec(
        "switching",
        "Switching terms and events (Figs. 6 and 16)",
        "Top: motor activation γ_μ (46), free-fall switch γ_a (35) and handover γ_R (40), with "
        "the events a (tossing detected), b (free fall detected) and c (recovery achieved) as "
        "in Fig. 16. Bottom: the handover conditions γ_θ (38) and γ_Ω (39), whose product "
        "(gated by γ_μ) is integrated into γ_R.",
        fig_switching.switching,
    ),
    FigureSpec(
        "free_fall_zoom",
        "Around the first free fall (zoom of Figs. 5 and 16)",
        "The same signals over the first deployment only, from the launch to the recovery when "
        "it comes within 3 s, so that a free fall of a few tenths of a second is readable in a "
        "long log.",
        fig_switching.free_fall_zoom,
        fig_switching.zoom_reason,
    ),
    FigureSpec(
        "references",
        "Recovery, user and desired quaternions (Figs. 7-9)",
        "Components of the recovery quaternion q_r (30), the sign-corrected user reference q_j "
        "(31) and their blend q_d (32), which follows q_r until γ_R hands over to q_j.",
        fig_attitude.references,
    ),
    FigureSpec(
        "attitude",
        "Attitude q against desired q_d (Figs. 10-13, 17-20)",
        "Each component of the vehicle's attitude quaternion (scalar first) against the desired"
        " attitude q_d. A sign change of q₀ marks a full 360° turn.",
        fig_attitude.attitude,
    ),
    FigureSpec(
        "euler",
        "Equivalent Euler angles, wrapped and unwrapped (Figs. 14, 21-23)",
        "ZYX roll, pitch and yaw of q (colour) and q_d (black, dashed) in degrees, for "
        "illustration only: left wrapped, showing the discontinuities the paper points out, "
        "right unwrapped.",
        fig_attitude.euler,
    ),
    FigureSpec(
        "altitude",
        "Altitude and vertical speed (Fig. 15)",
        "Measured altitude z with the reference z_d of (49)-(51) (held at z_usr until the "
        "recovery, then a ramp at v_zr down from z0), and the vertical speed.",
        fig_actuation.altitude,
        fig_actuation.altitude_reason,
    ),
    FigureSpec(
        "rates_error",
        "Body rates and attitude error",
        "Gyro body rates and the attitude error 2 ln(q_d* ⊗ q) that drives the torque law (37),"
        " in degrees.",
        fig_actuation.rates_error,
    ),
    FigureSpec(
        "actuation",
        "Torque, thrust and motors",
        "Torque (37) in N m, total thrust (8) with its limits F_min and F_max, rotor thrusts "
        "from the mixer (42) with their limits 0 and f_max (saturation is the normal case "
        "during a recovery), and motor speeds (47), which are zero until γ_μ rises.",
        fig_actuation.actuation,
    ),
    FigureSpec(
        "trajectory",
        "3-D trajectory with body axes",
        "Position of the vehicle (closed loop: the plant's truth) with its body axes x (red), y"
        " (green) and z (blue) drawn at even intervals along the path, the ground track in grey"
        " and the events lettered.",
        fig_trajectory.trajectory,
        fig_trajectory.trajectory_reason,
    ),
)


@dataclass
class ReportResult:
    """What :func:`write_report` wrote and how long each figure took [s]."""

    directory: Path
    figures: list[FigureEntry] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)

    @property
    def index(self) -> Path:
        """The report page."""
        return self.directory / "index.html"


def render_figures(
    ctx: ReportContext, directory: Path, formats: Sequence[str] = FORMATS
) -> tuple[list[FigureEntry], dict[str, float]]:
    """Draw every applicable figure into ``directory``; skipped ones carry their reason."""
    entries: list[FigureEntry] = []
    timings: dict[str, float] = {}
    with matplotlib.rc_context(cast(Any, RC)):
        for spec in FIGURES:
            t0 = time.perf_counter()
            reason = spec.skip(ctx)
            if reason is not None:
                entries.append(FigureEntry(spec.name, spec.title, spec.caption, None, (), reason))
                continue
            paths = save_figure(spec.draw(ctx), directory, spec.name, formats)
            png = next((p.read_bytes() for p in paths if p.suffix == ".png"), None)
            entries.append(
                FigureEntry(spec.name, spec.title, spec.caption, png, tuple(p.name for p in paths))
            )
            timings[spec.name] = time.perf_counter() - t0
    return entries, timings


def default_title(runs: Sequence[Run]) -> str:
    """'flightlog report: <input>' or 'flightlog comparison: A vs B'."""
    if len(runs) == 1:
        src = runs[0].trace.metadata.get("source") or runs[0].label
        return f"flightlog report: {Path(str(src)).name}"
    return "flightlog comparison: " + " vs ".join(r.label for r in runs)


def write_report(
    runs: Sequence[Run],
    out: str | Path,
    *,
    force: bool = False,
    title: str | None = None,
    formats: Sequence[str] = FORMATS,
) -> ReportResult:
    """Write the report of one run (or the comparison of two) into the directory ``out``.

    Raises :class:`~flightlog.errors.OutputError` when ``out`` exists and is
    not empty and ``force`` is false; nothing is written then.
    """
    ctx = ReportContext(tuple(runs))
    target = Path(out)
    with atomic_dir(target, force) as tmp:
        entries, timings = render_figures(ctx, tmp, formats)
        metrics = [run_metrics(r.trace) for r in ctx.runs]
        page = render_html(ctx, entries, metrics, title or default_title(runs))
        (tmp / "index.html").write_text(page, encoding="utf-8")
        payload = {
            "runs": [
                {"label": r.label, "events": r.trace.events.to_dict(), "metrics": metrics_dict(m)}
                for r, m in zip(ctx.runs, metrics, strict=True)
            ],
            "figures": {
                e.name: (list(e.files) if e.skipped is None else e.skipped) for e in entries
            },
        }
        (tmp / "metrics.json").write_text(json.dumps(payload, indent=1), encoding="utf-8")
    return ReportResult(target, entries, timings)
