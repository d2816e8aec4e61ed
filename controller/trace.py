"""The Trace: every intermediate signal of a controller run, plus its events.

Like python-control's ``TimeResponseData``: one object with the time vector,
named signals (:data:`controller.layout.TRACE_COLUMNS`), the detected events
(:mod:`controller.events`) and metadata, convertible with :meth:`Trace.to_frame`
and quick-looked with :meth:`Trace.plot`.  Writing it to files is :mod:`flightlog`'s job.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from controller.events import Anomaly, Events, GroundContact
from controller.layout import TRACE_COLUMNS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[np.float64]


def _gain(metadata: dict[str, Any], name: str) -> float | None:
    """A gain from the Trace's recorded parameters, or None."""
    value = (metadata.get("params") or {}).get("gains", {}).get(name)
    return float(value) if isinstance(value, int | float) else None


@dataclass(frozen=True)
class Trace:
    """Every intermediate signal of a controller run.

    Attributes
    ----------
    data : ``(N, len(columns))`` float64, column ``t`` first [SI units].
    columns : signal names (SPEC section 2, plus ``z_dot`` and ``gyro_*``).
    events : launches, free falls, recoveries, resets, anomalies and, when known, what
        the ground did (:mod:`controller.events`).
    metadata : parameters, actuator scaling, variant, source (JSON-ready); ``ground``
        and ``log_anomalies`` (when present) are restored into ``events``.
    """

    data: FloatArray
    columns: tuple[str, ...] = TRACE_COLUMNS
    events: Events = field(default_factory=Events)
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_array(cls, data: FloatArray, metadata: dict[str, Any] | None = None) -> Trace:
        """Wrap kernel output rows and detect the events in them."""
        meta = dict(metadata or {})
        col = {n: i for i, n in enumerate(TRACE_COLUMNS)}
        ground = meta.get("ground")
        events = Events.detect(
            data[:, col["t"]],
            data[:, col["gamma_mu"]],
            data[:, col["gamma_a"]],
            data[:, col["gamma_R"]],
            GroundContact.from_dict(ground) if isinstance(ground, dict) else None,
            data[:, col["acc_norm"]],
            _gain(meta, "alpha_mu"),
        )
        extra = meta.get("log_anomalies") or []
        if extra:
            events = events.with_anomalies(tuple(Anomaly.from_dict(a) for a in extra))
        return cls(data=data, events=events, metadata=meta)

    def with_ground(self, ground: GroundContact | None) -> Trace:
        """This Trace with ``ground`` as what the ground did (kept in ``metadata["ground"]``)."""
        meta = dict(self.metadata)
        meta["ground"] = None if ground is None else ground.to_dict()
        return replace(self, events=self.events.with_ground(ground), metadata=meta)

    def with_log_anomalies(self, anomalies: tuple[Anomaly, ...]) -> Trace:
        """This Trace with anomalies found in its log (kept in ``metadata["log_anomalies"]``)."""
        meta = dict(self.metadata)
        kept = [Anomaly.from_dict(a) for a in meta.get("log_anomalies") or []]
        meta["log_anomalies"] = [a.to_dict() for a in (*kept, *anomalies)]
        return replace(self, events=self.events.with_anomalies(anomalies), metadata=meta)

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
