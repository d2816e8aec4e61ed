"""The figure set of a report, in the paper's order.

Each :class:`FigureSpec` names its files, gives the heading and caption the
page shows, draws from a :class:`~flightlog.report.context.ReportContext`, and
may decline with a reason (no altitude, no position), which the page shows as
a note.  A caption is a fixed text or a function of the report, so that it can
say what the figure shows for this run (the zoom's window and what lies
outside it, where a trajectory comes from, what the altitude plot leaves out).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from matplotlib.figure import Figure

from flightlog.report.context import ReportContext
from flightlog.report.figures import actuation as fig_actuation
from flightlog.report.figures import attitude as fig_attitude
from flightlog.report.figures import switching as fig_switching
from flightlog.report.figures import trajectory as fig_trajectory


def _always(_: ReportContext) -> str | None:
    return None


@dataclass(frozen=True)
class FigureSpec:
    """One figure of the report: file stem, heading, caption, how to draw it, when to skip it."""

    name: str
    title: str
    caption: str | Callable[[ReportContext], str]
    draw: Callable[[ReportContext], Figure]
    skip: Callable[[ReportContext], str | None] = _always

    def caption_for(self, ctx: ReportContext) -> str:
        """The caption of this figure in this report."""
        return self.caption if isinstance(self.caption, str) else self.caption(ctx)


_GAPS = " Hatched: no data (a gap in the log; lines break there)."


FIGURES: tuple[FigureSpec, ...] = (
    FigureSpec(
        "acceleration",
        "Acceleration profile and detection thresholds (Fig. 5)",
        "Norm of the accelerometer's specific force with the free-fall threshold α_a of (35) "
        "and the launch threshold α_μ of (46). Shaded: free falls (γ_a < 0.5 for at least "
        "0.1 s; shorter dips at impacts or catches are not events). Letters: a tossing "
        "detected (γ_μ ≥ 0.5), b free fall detected, c recovery achieved (γ_R ≥ 0.5 after a "
        "launch), d crash, g soft ground contact, l landed, r controller reset, ! anomaly (listed "
        "under Events); dotted lines with text: the log's own mode changes and messages." + _GAPS,
        fig_switching.acceleration,
    ),
    FigureSpec(
        "switching",
        "Switching terms and events (Figs. 6 and 16)",
        "Top: motor activation γ_μ (46), free-fall switch γ_a (35) and handover γ_R (40), with "
        "the events a (tossing detected), b (free fall detected) and c (recovery achieved) as "
        "in Fig. 16 (b: free falls of at least 0.1 s; γ_a itself is drawn as computed, brief "
        "dips included). Bottom: the handover conditions γ_θ (38) and γ_Ω (39), whose product "
        "(gated by γ_μ) is integrated into γ_R.",
        fig_switching.switching,
    ),
    FigureSpec(
        "free_fall_zoom",
        "Around the first free fall (zoom of Figs. 5 and 16)",
        fig_switching.zoom_caption,
        fig_switching.free_fall_zoom,
        fig_switching.zoom_reason,
    ),
    FigureSpec(
        "references",
        "Recovery, user and desired quaternions (Figs. 7-9)",
        "Components of the recovery quaternion q_r (30), the sign-corrected user reference q_j "
        "(31) and their blend q_d (32), which follows q_r until γ_R hands over to q_j; with "
        "the signs the controller computed.",
        fig_attitude.references,
    ),
    FigureSpec(
        "attitude",
        "Attitude q against desired q_d (Figs. 10-13, 17-20)",
        "Each component of the vehicle's attitude quaternion (scalar first) against the desired"
        " attitude q_d. A sign change of q₀ marks a full 360° turn. q_d and −q_d are the same "
        "attitude: q_d is drawn with the sign nearest q, so the gap between the curves is the "
        "attitude error (the controller's own signs are in the references figure).",
        fig_attitude.attitude,
    ),
    FigureSpec(
        "euler",
        "Equivalent Euler angles, wrapped and unwrapped (Figs. 14, 21-23)",
        "ZYX roll, pitch and yaw of q (colour) and q_d (black, dashed) in degrees, for "
        "illustration only: left wrapped, showing the discontinuities the paper points out, "
        "right unwrapped, with q_d's roll and yaw drawn within 180° of q's (angles 360° apart "
        "are the same attitude).",
        fig_attitude.euler,
    ),
    FigureSpec(
        "altitude",
        "Altitude and vertical speed (Fig. 15)",
        fig_actuation.altitude_caption,
        fig_actuation.altitude,
        fig_actuation.altitude_reason,
    ),
    FigureSpec(
        "rates_error",
        "Body rates and attitude error",
        "Gyro body rates and the attitude error 2 ln(q_d* ⊗ q) that drives the torque law (37),"
        " in degrees, with its norm ‖e‖ (the angle between q and q_d as the controller sees "
        "it)." + _GAPS,
        fig_actuation.rates_error,
    ),
    FigureSpec(
        "actuation",
        "Torque, thrust and motors",
        "Torque (37) in N m, total thrust (8) with its limits F_min and F_max, rotor thrusts "
        "from the mixer (42) with their limits 0 and f_max (saturation is the normal case "
        "during a recovery), and motor speeds (47), which are zero until γ_μ rises. Motors "
        "are named by their place on the airframe (body x forward, y left) and spin seen from "
        "above.",
        fig_actuation.actuation,
    ),
    FigureSpec(
        "trajectory",
        "3-D trajectory with body axes",
        fig_trajectory.trajectory_caption,
        fig_trajectory.trajectory,
        fig_trajectory.trajectory_reason,
    ),
)
