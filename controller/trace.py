"""The Trace: every intermediate signal of a controller run, plus its events.

Like python-control's ``TimeResponseData``: one object with the time vector,
named signals (:data:`controller.layout.TRACE_COLUMNS`), the detected events
(:mod:`controller.events`) and metadata, convertible with :meth:`Trace.to_frame`
and quick-looked with :meth:`Trace.plot`.  Writing it to files is :mod:`flightlog`'s job.

Storage is by column (:class:`TraceColumns`): each signal is one float64 array,
``trace["gamma_R"]``.  A Trace made by :meth:`controller.DeploymentController.run`
holds what the compiled loop wrote (the signals that depend on the controller's
state), the inputs themselves for the signals that are copies of them (``t``,
``q``, ``gyro``, ``z``, ``z_dot``), and computes the signals that depend on one
sample alone (``q_r``, ``q_j``, the handover conditions, ``cos_xy``) the first
time one of them is read, once.  :attr:`Trace.data` is the ``(N, 45)`` table of
every column (made on first use when the Trace was not built from one).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from controller.events import Anomaly, Events, GroundContact
from controller.layout import TRACE_COLUMNS
from controller.params import VARIANT_ALIASES, VARIANTS

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

FloatArray = npt.NDArray[np.float64]

Derive = Callable[[int, int], FloatArray]
"""Computes a group of columns over the rows ``start:stop``: returns them as the rows of a
``(k, stop - start)`` array (the whole columns are ``derive(0, N)``)."""


class TraceColumns:
    """A Trace's signals by name, each an ``(N,)`` float64 array, some made on first use.

    ``arrays``: the columns at hand (views are kept, not copied); ``derived``:
    ``(names, derive)`` groups computed together the first time one of ``names``
    is read (thread-safe: a report draws figures and writes a recording at
    once); ``table``: the ``(N, ncol)`` array the columns view, when there is one.
    :meth:`rows` is a block of rows whose derived columns are computed for that block
    alone (a file written a block at a time never holds every column whole).
    """

    def __init__(
        self,
        n: int,
        arrays: Mapping[str, FloatArray],
        derived: Sequence[tuple[tuple[str, ...], Derive]] = (),
        table: FloatArray | None = None,
        names: tuple[str, ...] = TRACE_COLUMNS,
    ) -> None:
        self.n = n
        self.names = names
        self._arrays = dict(arrays)
        self._derived = {name: group for group in derived for name in group[0]}
        self._table = table
        self._lock = threading.Lock()
        missing = set(names) - set(self._arrays) - set(self._derived)
        if missing:
            raise ValueError(f"no way to make Trace column(s) {sorted(missing)}")

    @classmethod
    def from_table(cls, table: FloatArray, names: tuple[str, ...] = TRACE_COLUMNS) -> TraceColumns:
        """The columns of an ``(N, len(names))`` table, as views of it."""
        return cls(len(table), {c: table[:, i] for i, c in enumerate(names)}, table=table,
                   names=names)  # fmt: skip

    def __getitem__(self, name: str) -> FloatArray:
        a = self._arrays.get(name)
        if a is not None:
            return a
        if name not in self._derived:
            raise KeyError(f"no signal {name!r} in this Trace")
        with self._lock:
            if name not in self._arrays:
                names, derive = self._derived[name]
                block = derive(0, self.n)
                self._arrays.update(zip(names, block, strict=True))
        return self._arrays[name]

    def uncached(self, names: Sequence[str]) -> dict[str, FloatArray]:
        """The whole columns ``names``, each derived group computed once for this call and
        not kept: what is read once (event detection) does not stay in memory beside the
        rest (160 MB of a 10 M-row replay); a later read derives it again, the same bits."""
        got: dict[str, FloatArray] = {}
        for name in names:
            if name in got:
                continue
            a = self._arrays.get(name)
            if a is not None:
                got[name] = a
            elif name in self._derived:
                group, derive = self._derived[name]
                got.update(zip(group, derive(0, self.n), strict=True))
            else:
                raise KeyError(f"no signal {name!r} in this Trace")
        return {name: got[name] for name in names}

    def rows(self, start: int, stop: int) -> TraceColumns:
        """Rows ``start:stop`` (clipped to ``[0, N]``): columns at hand as views, derived
        ones (not yet made) computed for these rows alone when read, by the same ``derive``."""
        start, stop = max(0, min(start, self.n)), max(0, min(stop, self.n))
        stop = max(start, stop)
        arrays = {name: a[start:stop] for name, a in self._arrays.items()}
        groups = {group[0]: group for name, group in self._derived.items() if name not in arrays}
        derived = [(names, _shifted(derive, start)) for names, derive in groups.values()]
        return TraceColumns(stop - start, arrays, derived, names=self.names)

    def resolve(self) -> None:
        """Compute every derived column now (before forking workers that would each do it)."""
        for name in self._derived:
            self[name]

    @property
    def has_table(self) -> bool:
        """True when the columns are (already) views of one ``(N, ncol)`` table."""
        return self._table is not None

    @property
    def table(self) -> FloatArray:
        """Every column as one ``(N, ncol)`` float64 array (column-major when made here)."""
        if self._table is None:
            block = np.empty((len(self.names), self.n))
            for i, name in enumerate(self.names):
                block[i] = self[name]
            self._table = block.T
        return self._table

    def __getstate__(self) -> dict[str, Any]:
        self.resolve()
        state = dict(self.__dict__)
        del state["_lock"]
        state["_derived"] = {}
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()


def _shifted(derive: Derive, offset: int) -> Derive:
    """``derive`` on rows counted from ``offset``."""
    return lambda start, stop: derive(offset + start, offset + stop)


def _gain(metadata: dict[str, Any], name: str) -> float | None:
    """A gain from the Trace's recorded parameters, or None."""
    value = (metadata.get("params") or {}).get("gains", {}).get(name)
    return float(value) if isinstance(value, int | float) else None


def _gated(metadata: dict[str, Any]) -> bool | None:
    """Whether the recorded variant gates gamma_R on a free fall (None: not recorded)."""
    name = metadata.get("variant")
    if not isinstance(name, str):
        return None
    entry = VARIANTS.get(VARIANT_ALIASES.get(name, name))
    return None if entry is None else bool(entry[1])


@dataclass(frozen=True)
class Trace:
    """Every intermediate signal of a controller run.

    Attributes
    ----------
    store : the signals by name (:class:`TraceColumns`), SI units; read them as
        ``trace["name"]``.
    events : launches, free falls, recoveries, resets, anomalies and, when known, what
        the ground did (:mod:`controller.events`).
    metadata : parameters, actuator scaling, variant, source (JSON-ready); ``ground``
        and ``log_anomalies`` (when present) are restored into ``events``.
    """

    store: TraceColumns
    events: Events = field(default_factory=Events)
    metadata: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_array(cls, data: FloatArray, metadata: dict[str, Any] | None = None) -> Trace:
        """Wrap ``(N, len(TRACE_COLUMNS))`` kernel output rows and detect the events in them."""
        return cls.from_columns(TraceColumns.from_table(data), metadata)

    @classmethod
    def from_columns(cls, store: TraceColumns, metadata: dict[str, Any] | None = None) -> Trace:
        """Wrap ``store`` and detect the events in it."""
        meta = dict(metadata or {})
        ground = meta.get("ground")
        read = store.uncached(("t", "gamma_mu", "gamma_a", "gamma_R", "acc_norm"))
        events = Events.detect(
            read["t"],
            read["gamma_mu"],
            read["gamma_a"],
            read["gamma_R"],
            GroundContact.from_dict(ground) if isinstance(ground, dict) else None,
            read["acc_norm"],
            _gain(meta, "alpha_mu"),
            _gated(meta),
        )
        extra = meta.get("log_anomalies") or []
        if extra:
            events = events.with_anomalies(tuple(Anomaly.from_dict(a) for a in extra))
        return cls(store=store, events=events, metadata=meta)

    @property
    def columns(self) -> tuple[str, ...]:
        """Signal names (SPEC section 2, plus ``z_dot`` and ``gyro_*``)."""
        return self.store.names

    @property
    def data(self) -> FloatArray:
        """``(N, len(columns))`` float64 table, column ``t`` first [SI units].

        Made (and kept) on first use when the Trace holds separate columns: reading
        ``trace["name"]`` is the cheaper way to one signal.
        """
        return self.store.table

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
        return self.store.n

    def __getitem__(self, name: str) -> FloatArray:
        return self.store[name]

    def quaternion(self, prefix: str = "q") -> FloatArray:
        """``(N, 4)`` quaternion series: ``q``, ``q_r``, ``q_j`` or ``q_d``."""
        return np.stack([self[f"{prefix}_{c}"] for c in "wxyz"], axis=1)

    def to_frame(self) -> pd.DataFrame:
        """The signals as a pandas DataFrame with SPEC's column names."""
        import pandas as pd

        return pd.DataFrame({name: self[name] for name in self.columns}, columns=list(self.columns))

    def __repr__(self) -> str:
        """One line: ticks, span, variant, launch and recovery (not the signals)."""
        from controller.notebook import short_repr

        return short_repr(self)

    def summary(self) -> str:
        """Human lines: the source and the events."""
        from controller.notebook import summary

        return summary(self)

    def _repr_html_(self) -> str:
        """Jupyter's view: events, outcome and a small figure of the switches."""
        from controller.notebook import to_html

        return to_html(self)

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
