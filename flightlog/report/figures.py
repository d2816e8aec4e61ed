"""The figure set of a report, in the paper's order.

Each :class:`FigureSpec` names its files, gives the heading and caption the
page shows, draws from a :class:`~flightlog.report.context.ReportContext`, and
may decline with a reason (no altitude, no position), which the page shows as
a note.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from matplotlib.figure import Figure

from flightlog.report import fig_actuation, fig_attitude, fig_switching, fig_trajectory
from flightlog.report.context import ReportContext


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
        "Letters: a tossing detected (γ_μ ≥ 0.5), b free fall detected (each free fall of at "
        "least 0.1 s; shorter dips are only shaded), c recovery achieved (γ_R ≥ 0.5).",
        fig_switching.acceleration,
    ),
    FigureSpec(
        "switching",
        "Switching terms and events (Figs. 6 and 16)",
        "Top: motor activation γ_μ (46), free-fall switch γ_a (35) and handover γ_R (40), with "
        "the events a (tossing detected), b (free fall detected) and c (recovery achieved) as "
        "in Fig. 16 (b: free falls of at least 0.1 s). Bottom: the handover conditions γ_θ "
        "(38) and γ_Ω (39), whose product (gated by γ_μ) is integrated into γ_R.",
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
