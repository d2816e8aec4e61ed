"""What the interactive page draws: the report's time figures as sections of linked panels.

Each :class:`Section` mirrors one figure of :data:`flightlog.report.figures.catalog.FIGURES`
(same name, heading and caption; skipped for the same reason), split into the
same panels, with the same colours (:mod:`flightlog.report.style`), line styles
and units.  A :class:`Curve` names a column of the page's signal table
(:func:`signal_table`): a Trace column, a Trace column in degrees, or an Euler
angle, for one run.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from flightlog.report.context import ReportContext
from flightlog.report.figures import actuation as fig_actuation
from flightlog.report.figures import catalog as figures
from flightlog.report.figures.switching import thresholds
from flightlog.report.style import COMPONENT, MOTOR, MOTOR_WIDTHS, SIGNAL

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]

DEG = 180.0 / np.pi
_EULER = ("roll", "pitch", "yaw")
_SUB = {"w": "₀", "x": "₁", "y": "₂", "z": "₃"}
LIMIT = "#7f7f7f"
"""Colour of thresholds and limits (as in the figures)."""


@dataclass(frozen=True)
class Curve:
    """One line: signal ``key`` of run ``run``, its legend label, colour, dash and width."""

    key: str
    label: str
    colour: str
    run: int = 0
    dash: str = "solid"
    width: float = 1.3


@dataclass(frozen=True)
class Level:
    """A horizontal threshold or limit line: value, legend label, colour."""

    y: float
    label: str
    colour: str = LIMIT
    dash: str = "dashed"


@dataclass(frozen=True)
class Panel:
    """One plot: y-axis label (with unit), the unit for the hover, curves, limits, y range."""

    ylabel: str
    unit: str
    curves: tuple[Curve, ...]
    levels: tuple[Level, ...] = ()
    y_range: tuple[float, float] | None = None
    height: int = 190
    min_span: float = 0.0
    """A data range narrower than this is widened about its middle (a flat angle: readable)."""


@dataclass(frozen=True)
class Section:
    """One figure of the report as linked panels (``columns`` side by side)."""

    name: str
    title: str
    caption: str
    panels: tuple[Panel, ...]
    columns: int = 1
    keys: tuple[str, ...] = field(default=())


ROW_BLOCK = 8192
"""Rows of the signal table filled at a time (about 1.7 MB of it: it stays in cache)."""


def signal_table(ctx: ReportContext, run: int, keys: list[str]) -> F32Array:
    """``(N, len(keys))`` float32 values of run ``run`` in display units (degrees for angles).

    Trace columns are copied as blocks of adjacent columns when the Trace is
    held as a table (numpy gathers single columns of a wide table slowly; ``keys``
    in the Trace's order make few blocks), in float32 as the page carries them.
    Every single column (a Trace held by column, the scaled and the Euler ones)
    is written :data:`ROW_BLOCK` rows at a time: column by column over the whole
    table, each of its ~50 columns swept all 125 MB of it again (bench_replay.py,
    10 min at 1 kHz: this table was 1.3-2.3 s of the interactive page).
    """
    tr = ctx.runs[run].trace
    out = np.empty((len(tr), len(keys)), dtype=np.float32)
    trace_keys = [(j, tr.columns.index(k)) for j, k in enumerate(keys) if k in tr.columns]
    columns: list[tuple[int, FloatArray]] = []  # (j, source) copied as they are
    if tr.store.has_table:
        for j0, j1, i0 in _runs(trace_keys):
            out[:, j0:j1] = tr.data[:, i0 : i0 + j1 - j0]
    else:  # a Trace held by column (an open-loop run): no table to make, copy each column
        columns = [(j, tr[tr.columns[i]]) for j, i in trace_keys]
    scaled = [j for j, key in enumerate(keys) if key.startswith(("gyro_", "err_"))]
    euler: dict[tuple[str, bool], FloatArray] = {}
    angles: list[tuple[int, FloatArray]] = []  # (j, angle [rad]) written in degrees
    for j, key in enumerate(keys):
        if key.startswith(("eul_", "eulu_")):
            prefix = "q_d" if key.endswith("_d") else "q"
            series = _euler_angles(ctx, run, prefix, key.startswith("eulu_"), euler)
            angles.append((j, series[:, _EULER.index(key.split("_")[1])]))
    deg32 = np.float32(DEG)
    for r0 in range(0, len(tr), ROW_BLOCK):
        rows = slice(r0, r0 + ROW_BLOCK)
        block = out[rows]
        for j, col in columns:
            block[:, j] = col[rows]
        for j in scaled:
            block[:, j] *= deg32
        for j, ang in angles:
            block[:, j] = ang[rows] * DEG
    return out


def _euler_angles(
    ctx: ReportContext,
    run: int,
    prefix: str,
    unwrap: bool,
    done: dict[tuple[str, bool], FloatArray],
) -> FloatArray:
    """ZYX angles [rad] of ``prefix``, wrapped (:meth:`ReportContext.euler`) or unwrapped
    (``done`` keeps those: each unwrapping made once).

    The unwrapped angles are the wrapped ones with roll and yaw unwrapped, as
    :func:`~controller.quaternion.euler_zyx_array` makes them with ``unwrap=True``.
    """
    if not unwrap:
        return ctx.euler(run, prefix)
    if (prefix, True) not in done:
        ang = ctx.euler(run, prefix).copy()
        if len(ang) > 1:
            ang[:, 0] = np.unwrap(ang[:, 0])
            ang[:, 2] = np.unwrap(ang[:, 2])
        done[(prefix, True)] = ang
    return done[(prefix, True)]


def _runs(pairs: list[tuple[int, int]]) -> list[tuple[int, int, int]]:
    """``(j0, j1, i0)``: maximal runs where target ``j`` and source ``i`` both step by one."""
    out: list[tuple[int, int, int]] = []
    for j, i in pairs:
        if out and out[-1][1] == j and out[-1][2] + (j - out[-1][0]) == i:
            out[-1] = (out[-1][0], j + 1, out[-1][2])
        else:
            out.append((j, j + 1, i))
    return out


def _styles(ctx: ReportContext) -> list[tuple[int, str, str, str]]:
    """Per run: index, line dash, desired-line dash, legend suffix."""
    dashes = (("solid", "dashed"), ("dashed", "dotted"))
    return [
        (k, dashes[k][0], dashes[k][1], f" [{r.label}]" if ctx.compare else "")
        for k, r in enumerate(ctx.runs)
    ]


def _once(ctx: ReportContext, names: list[str]) -> list[tuple[int, str, str, str]]:
    """Runs to draw signals ``names`` for: one when both runs have them identical."""
    styles = _styles(ctx)
    return styles[:1] if ctx.same_signal(names) else styles


def _acceleration(ctx: ReportContext) -> tuple[Panel, ...]:
    curves = [
        Curve("acc_norm", "‖a‖" + sfx, SIGNAL["acc_norm"], k, d, 1.1)
        for k, d, _, sfx in _styles(ctx)
    ]
    a_a, a_mu = thresholds(ctx.runs[0].trace)
    levels = (
        Level(a_a, f"α_a = {a_a:.3g} m/s²: free fall below", SIGNAL["gamma_a"]),
        Level(a_mu, f"α_μ = {a_mu:.3g} m/s²: launch above", SIGNAL["gamma_mu"]),
    )
    return (Panel("specific force ‖a‖ [m/s²]", "m/s²", tuple(curves), levels, None, 230),)


def _switching(ctx: ReportContext) -> tuple[Panel, ...]:
    top, bottom = [], []
    for k, d, _, sfx in _styles(ctx):
        top += [
            Curve("gamma_mu", "γ_μ motors (46)" + sfx, SIGNAL["gamma_mu"], k, d),
            Curve("gamma_a", "γ_a free fall (35)" + sfx, SIGNAL["gamma_a"], k, d),
            Curve("gamma_R", "γ_R handover (40)" + sfx, SIGNAL["gamma_R"], k, d, 1.7),
        ]
        bottom += [
            Curve("gamma_theta", "γ_θ attitude near level (38)" + sfx, SIGNAL["gamma_theta"], k, d),
            Curve("gamma_Omega", "γ_Ω rates low (39)" + sfx, SIGNAL["gamma_Omega"], k, d),
        ]
    unit = (-0.05, 1.08)
    return (
        Panel("switch [-]", "", tuple(top), (), unit, 210),
        Panel("condition [-]", "", tuple(bottom), (), unit, 160),
    )


def _references(ctx: ReportContext) -> tuple[Panel, ...]:
    panels = []
    for prefix in ("q_r", "q_j", "q_d"):
        names = [f"{prefix}_{c}" for c in "wxyz"]
        curves = [
            Curve(f"{prefix}_{c}", f"{prefix}{_SUB[c]} ({c}){sfx}", COMPONENT[c], k, d, 1.1)
            for k, d, _, sfx in _once(ctx, names)
            for c in "wxyz"
        ]
        panels.append(Panel(f"{prefix} [-]", "", tuple(curves), (), (-1.08, 1.08), 170))
    return tuple(panels)


def _attitude(ctx: ReportContext) -> tuple[Panel, ...]:
    q_runs = _once(ctx, [f"q_{c}" for c in "wxyz"])
    panels = []
    for c in "wxyz":
        curves = [
            Curve(f"q_{c}", f"q{_SUB[c]} attitude{sfx}", COMPONENT[c], k, d, 1.5)
            for k, d, _, sfx in q_runs
        ]
        curves += [
            Curve(f"q_d_{c}", f"q_d{_SUB[c]} desired (32){sfx}", SIGNAL["desired"], k, dd, 1.1)
            for k, _, dd, sfx in _styles(ctx)
        ]
        axis = "scalar part" if c == "w" else f"{c} axis"
        panels.append(Panel(f"q{_SUB[c]} ({axis}) [-]", "", tuple(curves), (), (-1.08, 1.08), 150))
    return tuple(panels)


def _euler(ctx: ReportContext) -> tuple[Panel, ...]:
    q_runs = _once(ctx, [f"q_{c}" for c in "wxyz"])
    panels = []
    for name, c in zip(_EULER, "xyz", strict=True):
        for pre, what in (("eul", "wrapped"), ("eulu", "unwrapped")):
            curves = [
                Curve(f"{pre}_{name}", f"{name} of q{sfx}", COMPONENT[c], k, d, 1.4)
                for k, d, _, sfx in q_runs
            ]
            curves += [
                Curve(f"{pre}_{name}_d", f"{name} of q_d{sfx}", SIGNAL["desired"], k, dd, 1.1)
                for k, _, dd, sfx in _styles(ctx)
            ]
            lim = 90.0 if name == "pitch" else 180.0
            yr = (-lim * 1.08, lim * 1.08) if pre == "eul" else None
            flat = 0.0 if pre == "eul" else 200.0  # as the Euler figure shows a flat angle
            panels.append(Panel(f"{name} {what} [°]", "°", tuple(curves), (), yr, 150, flat))
    return tuple(panels)


def _altitude(ctx: ReportContext) -> tuple[Panel, ...]:
    top, bottom = [], []
    for k, d, dd, sfx in _styles(ctx):
        top += [
            Curve("z", "z altitude" + sfx, SIGNAL["z"], k, d, 1.5),
            Curve("z_d", "z_d reference (51)" + sfx, SIGNAL["z_d"], k, dd, 1.1),
        ]
        bottom.append(Curve("z_dot", "ż vertical speed" + sfx, SIGNAL["z_dot"], k, d, 1.4))
    return (
        Panel("altitude [m]", "m", tuple(top)),
        Panel("vertical speed [m/s]", "m/s", tuple(bottom), (Level(0.0, "ż = 0", LIMIT, "solid"),)),
    )


def _rates_error(ctx: ReportContext) -> tuple[Panel, ...]:
    gyro = [
        Curve(f"gyro_{c}", f"Ω_{c} body rate{sfx}", COMPONENT[c], k, d, 1.0)
        for k, d, _, sfx in _once(ctx, [f"gyro_{c}" for c in "xyz"])
        for c in "xyz"
    ]
    err = [
        Curve(f"err_{c}", f"e_{c} attitude error{sfx}", COMPONENT[c], k, d, 1.1)
        for k, d, _, sfx in _styles(ctx)
        for c in "xyz"
    ]
    return (
        Panel("body rate Ω [°/s]", "°/s", tuple(gyro)),
        Panel("error 2 ln(q_d* ⊗ q) [°]", "°", tuple(err)),
    )


def _actuation(ctx: ReportContext) -> tuple[Panel, ...]:
    lim = fig_actuation.limits(ctx.runs[0].trace)
    tau, F, f, w = [], [], [], []
    for k, d, _, sfx in _styles(ctx):
        tau += [
            Curve(f"tau_{c}", f"τ_{c} torque (37){sfx}", COMPONENT[c], k, d, 1.0) for c in "xyz"
        ]
        F.append(Curve("F", "F total thrust (8)" + sfx, SIGNAL["F"], k, d, 1.2))
        for i in range(4):
            f.append(Curve(f"f_{i + 1}", f"motor {i + 1}{sfx}", MOTOR[i], k, d, MOTOR_WIDTHS[i]))
            w.append(
                Curve(f"omega_{i + 1}", f"motor {i + 1}{sfx}", MOTOR[i], k, d, MOTOR_WIDTHS[i])
            )
    F_levels = (
        Level(lim["F_min"], f"F_min {lim['F_min']:.2f} N"),
        Level(lim["F_max"], f"F_max {lim['F_max']:.2f} N"),
    )
    f_levels = (Level(0.0, "0 N"), Level(lim["f_max"], f"f_max {lim['f_max']:.2f} N"))
    return (
        Panel("torque τ [N m]", "N m", tuple(tau)),
        Panel("thrust F [N]", "N", tuple(F), F_levels, (0.0, lim["F_max"] * 1.15), 160),
        Panel(
            "rotor thrust f_i [N]",
            "N",
            tuple(f),
            f_levels,
            (-0.05 * lim["f_max"], 1.18 * lim["f_max"]),
        ),
        Panel("motor speed ω_i [rad/s]", "rad/s", tuple(w)),
    )


PANELS: dict[str, Callable[[ReportContext], tuple[Panel, ...]]] = {
    "acceleration": _acceleration,
    "switching": _switching,
    "references": _references,
    "attitude": _attitude,
    "euler": _euler,
    "altitude": _altitude,
    "rates_error": _rates_error,
    "actuation": _actuation,
}
"""The time figures of the report, by their name in
:data:`~flightlog.report.figures.catalog.FIGURES`."""


def sections(ctx: ReportContext) -> tuple[list[Section], list[tuple[str, str]]]:
    """The sections to draw, in the report's order, and ``(title, reason)`` of those left out.

    ``free_fall_zoom`` is no section here (any plot zooms; the page's
    "first free fall" button shows its window) and ``trajectory`` is the page's
    3-D view.
    """
    out: list[Section] = []
    skipped: list[tuple[str, str]] = []
    for spec in figures.FIGURES:
        make = PANELS.get(spec.name)
        if make is None:
            continue
        reason = spec.skip(ctx)
        if reason is not None:
            skipped.append((spec.title, reason))
            continue
        panels = make(ctx)
        keys = tuple(dict.fromkeys(c.key for p in panels for c in p.curves))
        out.append(
            Section(
                spec.name,
                spec.title,
                spec.caption_for(ctx),
                panels,
                2 if spec.name == "euler" else 1,
                keys,
            )
        )
    return out, skipped
