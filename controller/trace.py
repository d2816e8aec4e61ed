"""The Trace: every intermediate signal of a controller run, plus its events.

Like python-control's ``TimeResponseData``: one object with the time vector,
named signals (:data:`controller.layout.TRACE_COLUMNS`), the detected events and
metadata, convertible with :meth:`Trace.to_frame` and quick-looked with
:meth:`Trace.plot`.  Writing it to files is :mod:`flightlog`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from controller.layout import TRACE_COLUMNS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[np.float64]


def _rising(t: FloatArray, x: FloatArray, level: float) -> list[float]:
    """Times where ``x`` first reaches ``level`` after being below it."""
    above = x >= level
    idx = np.flatnonzero(above[1:] & ~above[:-1]) + 1
    if len(above) and above[0]:
        idx = np.concatenate([[0], idx])
    return [float(t[i]) for i in idx]


def _intervals_below(t: FloatArray, x: FloatArray, level: float) -> list[tuple[float, float]]:
    """``(start, end)`` of every run of samples with ``x < level``."""
    below = x < level
    if not below.any():
        return []
    edges = np.diff(below.astype(np.int8))
    starts = [int(i) for i in np.flatnonzero(edges == 1) + 1]
    ends = [int(i) for i in np.flatnonzero(edges == -1)]
    if below[0]:
        starts.insert(0, 0)
    if below[-1]:
        ends.append(len(x) - 1)
    return [(float(t[a]), float(t[b])) for a, b in zip(starts, ends, strict=True)]


@dataclass(frozen=True, slots=True)
class Events:
    """Events of SPEC section 2, for every deployment in the run.

    ``launches``: times gamma_mu rises through 0.5; ``free_falls``: intervals with
    gamma_a < 0.5;
    ``recoveries``: times gamma_R rises through 0.5.  Times in seconds.
    """

    launches: tuple[float, ...] = ()
    free_falls: tuple[tuple[float, float], ...] = ()
    recoveries: tuple[float, ...] = ()

    @property
    def t_launch(self) -> float | None:
        """First launch [s], or None."""
        return self.launches[0] if self.launches else None

    @property
    def t_recovered(self) -> float | None:
        """First recovery [s], or None."""
        return self.recoveries[0] if self.recoveries else None

    @classmethod
    def detect(
        cls, t: FloatArray, gamma_mu: FloatArray, gamma_a: FloatArray, gamma_R: FloatArray
    ) -> Events:
        """Find the events in the switch signals."""
        return cls(
            launches=tuple(_rising(t, gamma_mu, 0.5)),
            free_falls=tuple(_intervals_below(t, gamma_a, 0.5)),
            recoveries=tuple(_rising(t, gamma_R, 0.5)),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready form."""
        return {
            "t_launch": self.t_launch,
            "t_recovered": self.t_recovered,
            "launches": list(self.launches),
            "free_falls": [list(iv) for iv in self.free_falls],
            "recoveries": list(self.recoveries),
        }

    def summary(self) -> str:
        """A few human lines: launch, free falls, recovery."""

        def fmt(x: float | None) -> str:
            return "none" if x is None else f"{x:.3f} s"

        lines = [f"launch (gamma_mu >= 0.5):   {', '.join(map(fmt, self.launches)) or 'none'}"]
        if self.free_falls:
            shown = [f"{a:.3f}-{b:.3f} s ({b - a:.3f} s)" for a, b in self.free_falls[:6]]
            more = len(self.free_falls) - len(shown)
            lines.append(
                "free fall (gamma_a < 0.5):  "
                + ", ".join(shown)
                + (f", and {more} more" if more > 0 else "")
            )
        else:
            lines.append("free fall (gamma_a < 0.5):  none")
        lines.append(
            f"recovered (gamma_R >= 0.5): {', '.join(map(fmt, self.recoveries)) or 'none'}"
        )
        return "\n".join(lines)


@dataclass(frozen=True)
class Trace:
    """Every intermediate signal of a controller run.

    Attributes
    ----------
    data : ``(N, len(columns))`` float64, column ``t`` first [SI units].
    columns : signal names (SPEC section 2, plus ``z_dot`` and ``gyro_*``).
    events : launches, free-fall intervals, recoveries.
    metadata : parameters, actuator scaling, variant, source (JSON-ready).
    """

    data: FloatArray
    columns: tuple[str, ...] = TRACE_COLUMNS
    events: Events = field(default_factory=Events)
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_array(cls, data: FloatArray, metadata: dict[str, Any] | None = None) -> Trace:
        """Wrap kernel output rows and detect the events in them."""
        col = {n: i for i, n in enumerate(TRACE_COLUMNS)}
        events = Events.detect(
            data[:, col["t"]],
            data[:, col["gamma_mu"]],
            data[:, col["gamma_a"]],
            data[:, col["gamma_R"]],
        )
        return cls(data=data, events=events, metadata=dict(metadata or {}))

    @property
    def time(self) -> FloatArray:
        """Tick times [s]."""
        return self["t"]

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def __getitem__(self, name: str) -> FloatArray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KeyError(f"no signal {name!r} in this Trace") from None

    def quaternion(self, prefix: str = "q") -> FloatArray:
        """``(N, 4)`` quaternion series: ``q``, ``q_r``, ``q_j`` or ``q_d``."""
        return np.stack([self[f"{prefix}_{c}"] for c in "wxyz"], axis=1)

    def to_frame(self) -> pd.DataFrame:
        """The signals as a pandas DataFrame with SPEC's column names."""
        import pandas as pd

        return pd.DataFrame(self.data, columns=list(self.columns))

    def plot(self) -> Figure:
        """A quick look: switches, attitude error and motor speeds (full reports: flightlog)."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7), layout="constrained")
        t = self.time
        for name in ("gamma_mu", "gamma_a", "gamma_R"):
            axes[0].plot(t, self[name], label=name)
        axes[0].set_ylabel("switch [-]")
        axes[0].legend(loc="upper right")
        for c in "xyz":
            axes[1].plot(t, self[f"err_{c}"], label=f"err_{c}")
        axes[1].set_ylabel("error [rad]")
        axes[1].legend(loc="upper right")
        for k in range(1, 5):
            axes[2].plot(t, self[f"omega_{k}"], label=f"omega_{k}")
        axes[2].set_ylabel("motor speed [rad/s]")
        axes[2].set_xlabel("time [s]")
        axes[2].legend(loc="upper right")
        return fig
