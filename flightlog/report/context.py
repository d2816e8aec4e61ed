"""What a report is drawn from: one or two labelled runs and their shared axes.

A :class:`Run` is a Trace with a label and, for closed-loop runs, the plant's
true trajectory.  :class:`ReportContext` gathers the runs of one report (one
for ``flightlog report``, two for ``flightlog compare``), their common time
span, their event marks (:mod:`flightlog.report.marks`) and their data gaps,
and draws decimated lines in the run's style, broken at the gaps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd
from matplotlib.axes import Axes

from controller import Trace
from controller.quaternion import euler_zyx_array
from flightlog.log.align import stream_gaps
from flightlog.log.types import LogEvent
from flightlog.report.decimate import envelope, window
from flightlog.report.marks import EventMark, event_marks
from flightlog.report.style import (
    DESIRED_STYLES,
    RUN_STYLES,
    draw_events,
    set_time_axis,
    shade_free_falls,
    shade_gaps,
)

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Trajectory:
    """A vehicle's path: position and attitude over time (closed loop: the plant's truth).

    Attributes
    ----------
    t : ``(N,)`` time [s], on the Trace's clock.
    position : ``(N, 3)`` position in the world frame (ENU) [m].
    attitude : ``(N, 4)`` attitude quaternions, scalar first, body to world.
    rotor : ``(N, 4)`` the plant's actual rotor speeds [rad/s] (after the ESC start-up and
        the rotor lag), None when the run has none (a replayed real log).
    """

    t: FloatArray
    position: FloatArray
    attitude: FloatArray
    rotor: FloatArray | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.position.shape != (n, 3) or self.attitude.shape != (n, 4):
            raise ValueError(
                f"trajectory shapes: t {self.t.shape}, position {self.position.shape} "
                f"(want ({n}, 3)), attitude {self.attitude.shape} (want ({n}, 4))"
            )

    @classmethod
    def from_truth(cls, truth: pd.DataFrame) -> Trajectory | None:
        """From a FlightLog ``truth`` stream (``t, x, y, z, q_w..q_z``); None when incomplete."""
        need = ["t", "x", "y", "z", "q_w", "q_x", "q_y", "q_z"]
        if any(c not in truth.columns for c in need) or len(truth) == 0:
            return None
        arr = truth[need].to_numpy(dtype=np.float64)
        rotors = [f"rotor_{i}" for i in range(1, 5)]
        rotor = None
        if all(c in truth.columns for c in rotors):
            rotor = truth[rotors].to_numpy(dtype=np.float64)
        return cls(arr[:, 0].copy(), arr[:, 1:4].copy(), arr[:, 4:8].copy(), rotor)

    def at(self, t: FloatArray) -> FloatArray:
        """Position ``(len(t), 3)`` [m] at times ``t``, linearly interpolated."""
        return np.stack([np.interp(t, self.t, self.position[:, k]) for k in range(3)], axis=1)


@dataclass(frozen=True)
class Run:
    """One labelled controller run in a report.

    ``log_events`` are the mode changes and messages of the log it replays
    (:attr:`flightlog.log.types.FlightLog.events`), on the Trace's clock.
    """

    label: str
    trace: Trace
    trajectory: Trajectory | None = None
    log_events: tuple[LogEvent, ...] = ()


def break_at(
    t: FloatArray, y: FloatArray, gaps: Sequence[tuple[float, float]]
) -> tuple[FloatArray, FloatArray]:
    """``(t, y)`` with a NaN point inside every gap, so that a line breaks there."""
    if not gaps or len(t) < 2:
        return t, y
    ends = np.array([b for _, b in gaps])
    mids = np.array([(a + b) / 2 for a, b in gaps])
    pos = np.searchsorted(t, ends, side="left")
    keep = (pos > 0) & (pos < len(t))
    if not keep.any():
        return t, y
    pos, mids = pos[keep], mids[keep]
    return np.insert(t, pos, mids), np.insert(y.astype(np.float64), pos, np.nan, axis=0)


def unique_labels(labels: Sequence[str]) -> list[str]:
    """``labels`` with duplicates told apart by an ``A``/``B`` suffix."""
    out = [lab or f"run {chr(65 + k)}" for k, lab in enumerate(labels)]
    if len(set(out)) < len(out):
        out = [f"{lab} ({chr(65 + k)})" for k, lab in enumerate(out)]
    return out


@dataclass
class ReportContext:
    """The runs of one report, their common time span and their event marks."""

    runs: tuple[Run, ...]
    t0: float = 0.0
    t1: float = 0.0
    marks: list[EventMark] = field(default_factory=list)
    _decimated: dict[int, tuple[FloatArray, FloatArray]] = field(default_factory=dict, repr=False)
    _quaternions: dict[tuple[int, str], FloatArray] = field(default_factory=dict, repr=False)
    _euler: dict[tuple[int, str], FloatArray] = field(default_factory=dict, repr=False)
    _gaps: dict[int, list[tuple[float, float]]] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if not self.runs or len(self.runs) > 2:
            raise ValueError(f"a report shows one or two runs, got {len(self.runs)}")
        if any(len(r.trace) == 0 for r in self.runs):
            raise ValueError("a report needs a Trace with at least one tick")
        self.t0 = min(float(r.trace.time[0]) for r in self.runs)
        self.t1 = max(float(r.trace.time[-1]) for r in self.runs)
        self.marks = sorted(
            (m for k, r in enumerate(self.runs) for m in event_marks(r.trace, k, r.log_events)),
            key=lambda m: m.t,
        )

    @property
    def labels(self) -> list[str]:
        """Run labels, in order."""
        return [r.label for r in self.runs]

    @property
    def indices(self) -> range:
        """Run indices, in order."""
        return range(len(self.runs))

    @property
    def compare(self) -> bool:
        """True when two runs are overlaid."""
        return len(self.runs) > 1

    def has(self, name: str) -> bool:
        """True when any run has a finite value of signal ``name``."""
        return any(bool(np.isfinite(r.trace[name]).any()) for r in self.runs)

    def same_signal(self, names: Sequence[str]) -> bool:
        """True when every run has identical values of ``names`` (e.g. the logged attitude)."""
        if not self.compare:
            return True
        a, b = (r.trace for r in self.runs)
        if len(a) != len(b):
            return False
        return all(np.array_equal(a[n], b[n], equal_nan=True) for n in names)

    def decimated(self, run: int) -> tuple[FloatArray, FloatArray]:
        """Run ``run``'s whole Trace decimated for drawing: times ``(M,)``, rows ``(M, ncol)``.

        Computed once per run, in one pass over the Trace (see :mod:`.decimate`).
        """
        if run not in self._decimated:
            tr = self.runs[run].trace
            if tr.store.has_table:  # rows of one table (a simulation, a Trace file)
                self._decimated[run] = envelope(tr.time, tr.data)
            else:  # separate columns (an open-loop run): one contiguous column at a time
                parts = [envelope(tr.time, tr[name])[1] for name in tr.columns]
                self._decimated[run] = (envelope(tr.time, tr.time)[0], np.column_stack(parts))
        return self._decimated[run]

    def gaps(self, run: int) -> list[tuple[float, float]]:
        """``(start, end)`` [s] of the run's data gaps: ticks further apart than
        :func:`flightlog.log.align.stream_gaps` allows (``max(0.1 s, 5 x median)``)."""
        if run not in self._gaps:
            t = self.runs[run].trace.time
            self._gaps[run] = [(g.start, g.end) for g in stream_gaps("ticks", t)]
        return self._gaps[run]

    def quaternion(self, run: int, prefix: str) -> FloatArray:
        """``(N, 4)`` contiguous quaternion ``prefix`` (``q``, ``q_d``, ...) of a run, cached."""
        key = (run, prefix)
        if key not in self._quaternions:
            tr = self.runs[run].trace
            i = tr.columns.index(f"{prefix}_w")
            if tr.store.has_table and tr.columns[i : i + 4] == tuple(
                f"{prefix}_{c}" for c in "wxyz"
            ):
                q = np.ascontiguousarray(tr.data[:, i : i + 4])  # one pass over the rows
            else:
                q = tr.quaternion(prefix)
            self._quaternions[key] = q
        return self._quaternions[key]

    def euler(self, run: int, prefix: str) -> FloatArray:
        """``(N, 3)`` ZYX Euler angles [rad] (roll, pitch, yaw; wrapped) of quaternion
        ``prefix`` of a run, cached: read, not written, by the figures and the page."""
        key = (run, prefix)
        if key not in self._euler:
            angles = euler_zyx_array(self.quaternion(run, prefix))
            angles.flags.writeable = False
            self._euler[key] = angles
        return self._euler[key]

    def line(
        self,
        ax: Axes,
        run: int,
        y: str | FloatArray,
        *,
        colour: str,
        label: str | None = None,
        desired: bool = False,
        span: tuple[float, float] | None = None,
        scale: float = 1.0,
        **kw: Any,
    ) -> None:
        """Plot ``y`` of run ``run``: a Trace column name, or an ``(N,)`` array on its ticks.

        Decimated for drawing, in the run's line style (the legend names the
        runs by style, so ``label`` is the signal's only); ``desired`` draws a
        reference (dashed); ``span`` [s] restricts to a window first (zoomed
        figures); ``scale`` multiplies the values (e.g. rad to degrees, > 0).
        """
        trace = self.runs[run].trace
        if isinstance(y, str) and span is None:
            td, rows = self.decimated(run)
            yd = rows[:, trace.columns.index(y)]
        else:
            t = trace.time
            values = trace[y] if isinstance(y, str) else y
            if span is not None:
                sl = window(t, *span)
                t, values = t[sl], values[sl]
            td, yd = envelope(t, values)
        td, yd = break_at(td, yd, self.gaps(run))
        styles = DESIRED_STYLES if desired else RUN_STYLES
        ax.plot(
            td, yd * scale if scale != 1.0 else yd, color=colour, ls=styles[run], label=label, **kw
        )

    def decorate(
        self,
        axes: Sequence[Axes],
        letters_on: Sequence[Axes] = (),
        span: tuple[float, float] | None = None,
    ) -> None:
        """Time limits, free-fall shading and event lines on ``axes``; letters above ``letters_on``.

        Call after the data are drawn.  ``span`` [s] zooms in (default: the
        whole common span); only the x label of bottom-row axes is shown.
        """
        t0, t1 = span if span is not None else (self.t0, self.t1)
        for ax in axes:
            spec = ax.get_subplotspec()
            set_time_axis(ax, t0, t1, label=spec is None or spec.is_last_row())
            for k, run in enumerate(self.runs):
                shade_free_falls(ax, run.trace, k)
                shade_gaps(ax, self.gaps(k))
        marks = [m for m in self.marks if t0 <= m.t <= t1]
        draw_events(axes, marks)
        for ax in letters_on:
            draw_events([], marks, letters_on=ax)
