"""The deployment controller: a stateful ``step`` and a whole-series ``run``.

Both call the same compiled tick (:func:`controller.kernel.step_kernel`), so a
closed-loop simulation and an open-loop replay of the same samples give the
same numbers.  Input checks happen here, at the boundary:

* NaN or infinite accelerometer, gyro or attitude samples, and time that does
  not strictly increase, raise :class:`~controller.errors.InputError` naming the
  field and the sample index (nothing NaN ever reaches the integrators);
* a non-unit attitude or pilot quaternion is normalised, with one
  :class:`~controller.errors.FlightlogWarning` saying how many samples and the
  worst norm; a zero quaternion is an error;
* a NaN altitude or vertical speed means "not measured" (see
  :func:`controller.laws.thrust`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import numpy.typing as npt

from controller import layout as L
from controller.errors import FlightlogWarning, InputError
from controller.kernel import (
    DERIVED_GROUPS,
    N_RUN,
    RUN_COLUMNS,
    derive_kernel,
    new_state,
    reset_state,
    run_kernel,
    step_kernel,
)
from controller.params import ControllerParams
from controller.rows import row_norms
from controller.trace import Trace, TraceColumns

FloatArray = npt.NDArray[np.float64]

UNIT_TOLERANCE = 1e-6
"""Quaternions whose norm is further than this from 1 are normalised with a warning."""


def _constant(value: npt.ArrayLike, n: int, width: int) -> FloatArray:
    """One value for every one of ``n`` samples, as a read-only view of one row (stride 0:
    the default ``q_usr`` of a 10 M-sample log was 320 MB of identity quaternions)."""
    row = np.array(value, dtype=np.float64).reshape(width)
    return np.broadcast_to(row, (n, width)) if width > 1 else np.broadcast_to(row[0], (n,))


def is_constant(a: FloatArray) -> bool:
    """True for a series that is one row repeated (:func:`_constant`'s views)."""
    return a.ndim > 0 and a.shape[0] > 1 and a.strides[0] == 0


def _column(x: npt.ArrayLike | None, n: int, width: int, fill: Sequence[float]) -> FloatArray:
    if x is None:
        return _constant(fill, n, width)
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 1 and width == 1 and a.shape[0] == n:
        return np.ascontiguousarray(a)
    if a.ndim == 1 and a.shape == (width,) and width > 1:  # one value for every sample
        return _constant(a, n, width)
    if a.ndim == 0:
        return _constant(a, n, 1)
    return np.ascontiguousarray(a.reshape(n, width))


def _check_finite(name: str, a: FloatArray) -> None:
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.flatnonzero(bad.reshape(len(a), -1).any(axis=1))[0])
        values = ", ".join(f"{float(v):g}" for v in np.atleast_1d(a[i]))
        raise InputError(name, i, f"not finite ({values})")


def _unit(name: str, q: FloatArray) -> FloatArray:
    constant = is_constant(q)
    rows = q[:1] if constant else q  # a constant series: its one row checked for all
    _check_finite(name, rows)
    norm = row_norms(rows)
    if (norm == 0).any():
        raise InputError(name, int(np.flatnonzero(norm == 0)[0]), "zero quaternion")
    off = np.abs(norm - 1.0) > UNIT_TOLERANCE
    if off.any():
        worst = float(norm[np.argmax(np.abs(norm - 1.0))])
        warnings.warn(
            f"{name}: {len(q) if constant else int(off.sum())} of {len(q)} quaternions were "
            f"not unit (worst norm {worst:.6g}); normalised",
            FlightlogWarning,
            stacklevel=4,
        )
        unit = np.ascontiguousarray(rows / norm[:, None])
        return _constant(unit[0], len(q), 4) if constant else unit
    return q


def _read_only(a: FloatArray) -> FloatArray:
    """A read-only C-contiguous view (no copy when possible).

    numba compiles a kernel once per argument type, and a read-only array is
    another type than a writable one: logs read from Arrow or memory maps give
    read-only arrays, others writable ones.  Passing every series read-only
    makes :func:`~controller.kernel.run_kernel` compile for one signature only.
    """
    if is_constant(a):  # already read-only; copying would make the N rows it stands for
        return a.view()
    view = np.ascontiguousarray(a, dtype=np.float64).view()
    view.flags.writeable = False
    return view


def _compact(a: FloatArray) -> FloatArray:
    """What a kernel reads of a series: a constant one as its one row
    (:func:`~controller.kernel.row_of`), any other as it is."""
    return _read_only(a[:1]) if is_constant(a) else a


def _derived(
    group: int, p: FloatArray, acc: FloatArray, gyro: FloatArray, q: FloatArray,
    z: FloatArray, z_dot: FloatArray, q_usr: FloatArray, run: FloatArray, start: int, stop: int,
) -> FloatArray:  # fmt: skip
    """The columns of :data:`~controller.kernel.DERIVED_GROUPS` ``[group]`` over the samples
    ``start:stop``, ``(n, stop - start)`` (the same bits as those rows of the whole run)."""
    rows = slice(start, stop)
    out = np.empty((len(DERIVED_GROUPS[group]), len(q[rows])))
    block = np.ascontiguousarray(run[:, rows])  # no copy for the whole run; one type to compile
    derive_kernel(group, p, acc[rows], gyro[rows], q[rows], _compact(z[rows]),
                  _compact(z_dot[rows]), _compact(q_usr[rows]), block, out)  # fmt: skip
    return out


def _run_columns(
    out: FloatArray, p: FloatArray, t: FloatArray, acc: FloatArray, gyro: FloatArray,
    q: FloatArray, z: FloatArray, z_dot: FloatArray, q_usr: FloatArray,
) -> TraceColumns:  # fmt: skip
    """A run's Trace columns: what the kernel wrote, the inputs, the derived groups."""
    cols = dict(zip(RUN_COLUMNS, out, strict=True))
    cols.update(t=t, z=z, z_dot=z_dot)
    cols.update({f"q_{c}": q[:, k] for k, c in enumerate("wxyz")})
    cols.update({f"gyro_{c}": gyro[:, k] for k, c in enumerate("xyz")})
    p = p.copy()
    groups = [
        (names, partial(_derived, g, p, acc, gyro, q, z, z_dot, q_usr, out))
        for g, names in enumerate(DERIVED_GROUPS)
    ]
    return TraceColumns(len(t), cols, groups)


@dataclass(frozen=True)
class ControllerInputs:
    """A logged or simulated series of controller inputs (N samples, SI, body FLU, world ENU).

    Attributes
    ----------
    t : ``(N,)`` tick times [s], strictly increasing.
    acc : ``(N, 3)`` specific force [m/s^2] (level at rest reads ``(0, 0, +9.81)``).
    gyro : ``(N, 3)`` body rate [rad/s].
    q : ``(N, 4)`` attitude, scalar first, body to world.
    z, z_dot : ``(N,)`` altitude [m] and vertical speed [m/s]; NaN where not measured.
    q_usr : ``(N, 4)`` pilot attitude reference (default identity).
    z_usr : ``(N,)`` pilot altitude reference [m] (default 0.5, the paper's).

    A default, or one value given for every sample, is a read-only view of that one row
    repeated (no memory per sample).
    """

    t: FloatArray
    acc: FloatArray
    gyro: FloatArray
    q: FloatArray
    z: FloatArray = field(default_factory=lambda: np.empty(0))
    z_dot: FloatArray = field(default_factory=lambda: np.empty(0))
    q_usr: FloatArray = field(default_factory=lambda: np.empty(0))
    z_usr: FloatArray = field(default_factory=lambda: np.empty(0))

    @classmethod
    def from_arrays(
        cls,
        t: npt.ArrayLike,
        acc: npt.ArrayLike,
        gyro: npt.ArrayLike,
        q: npt.ArrayLike,
        z: npt.ArrayLike | None = None,
        z_dot: npt.ArrayLike | None = None,
        q_usr: npt.ArrayLike | None = None,
        z_usr: npt.ArrayLike | float | None = None,
    ) -> ControllerInputs:
        """Validate and shape the inputs (see the module docstring for the rules)."""
        tt = np.ascontiguousarray(np.asarray(t, dtype=np.float64).ravel())
        n = len(tt)
        if n == 0:
            raise InputError("t", None, "no samples")
        _check_finite("t", tt)
        steps = np.diff(tt)
        if (steps <= 0).any():
            i = int(np.flatnonzero(steps <= 0)[0]) + 1
            raise InputError("t", i, f"time does not increase ({tt[i - 1]!r} then {tt[i]!r})")
        a = _column(acc, n, 3, (0.0, 0.0, 0.0))
        w = _column(gyro, n, 3, (0.0, 0.0, 0.0))
        _check_finite("acc", a)
        _check_finite("gyro", w)
        qq = _unit("q", _column(q, n, 4, (1.0, 0.0, 0.0, 0.0)))
        zz = _column(z, n, 1, (np.nan,))
        zd = _column(z_dot, n, 1, (np.nan,))
        qu = _unit("q_usr", _column(q_usr, n, 4, (1.0, 0.0, 0.0, 0.0)))
        zu = _column(z_usr, n, 1, (0.5,))
        _check_finite("z_usr", zu)
        return cls(tt, a, w, qq, zz, zd, qu, zu)

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True, slots=True)
class StepOutput:
    """One tick's signals; ``row`` is the Trace row, named by ``TRACE_COLUMNS``."""

    row: FloatArray

    def __getitem__(self, name: str) -> float:
        return float(self.row[L.TRACE_COLUMNS.index(name)])

    @property
    def omega(self) -> FloatArray:
        """Rotor speed commands (47) [rad/s], shape (4,)."""
        return self.row[L.C_OMEGA : L.C_OMEGA + 4].copy()

    @property
    def tau(self) -> FloatArray:
        """Commanded torque (37) [N m], shape (3,)."""
        return self.row[L.C_TAU : L.C_TAU + 3].copy()

    @property
    def thrust(self) -> float:
        """Commanded total thrust (8) [N]."""
        return float(self.row[L.C_F])


class DeploymentController:
    """The paper's launch detection, recovery and handover controller.

    >>> ctl = DeploymentController()
    >>> out = ctl.step(0.0, acc=(0, 0, 9.81), gyro=(0, 0, 0), q=(1, 0, 0, 0))
    >>> out["gamma_mu"]
    0.0
    """

    def __init__(self, params: ControllerParams | None = None) -> None:
        self.params = params if params is not None else ControllerParams()
        self._p = self.params.pack()
        self._s = new_state()
        self._t_last = -np.inf

    def reset(self) -> None:
        """Forget everything, including the clock (a new controller on the ground)."""
        self._s = new_state()
        self._t_last = -np.inf

    def new_deployment(self) -> None:
        """Clear integrals and latches as after a landing (section VI), keep the clock."""
        reset_state(self._s)

    @property
    def resets(self) -> int:
        """How many landing resets happened so far."""
        return int(self._s[L.S_RESETS])

    def metadata(self) -> dict[str, object]:
        """Parameters, scaling and variant, for a Trace's metadata."""
        return {
            "params": self.params.to_mapping(),
            "scaling": self.params.actuator_scaling.name,
            "variant": self.params.variant,
        }

    def step(
        self,
        t: float,
        acc: Sequence[float] | FloatArray,
        gyro: Sequence[float] | FloatArray,
        q: Sequence[float] | FloatArray,
        z: float = float("nan"),
        z_dot: float = float("nan"),
        q_usr: Sequence[float] | FloatArray = (1.0, 0.0, 0.0, 0.0),
        z_usr: float = 0.5,
    ) -> StepOutput:
        """One tick at time ``t`` [s]; same units and rules as :class:`ControllerInputs`."""
        if not np.isfinite(t) or t <= self._t_last:
            raise InputError("t", None, f"time {t!r} does not increase (last {self._t_last!r})")
        a = np.asarray(acc, dtype=np.float64)
        w = np.asarray(gyro, dtype=np.float64)
        for name, v in (("acc", a), ("gyro", w)):
            if v.shape != (3,) or not np.isfinite(v).all():
                raise InputError(name, None, f"expected 3 finite values, got {v!r}")
        qq = _unit("q", np.asarray(q, dtype=np.float64).reshape(1, 4))[0]
        qu = _unit("q_usr", np.asarray(q_usr, dtype=np.float64).reshape(1, 4))[0]
        out = np.empty(L.N_COLS)
        step_kernel(
            self._p, self._s, float(t), a[0], a[1], a[2], w[0], w[1], w[2],
            (qq[0], qq[1], qq[2], qq[3]), float(z), float(z_dot),
            (qu[0], qu[1], qu[2], qu[3]), float(z_usr), out,
        )  # fmt: skip
        self._t_last = float(t)
        return StepOutput(out)

    def run(self, inputs: ControllerInputs, out: FloatArray | None = None) -> Trace:
        """Every sample of ``inputs`` through the controller, continuing from its state.

        The Trace keeps the inputs it copies (``t``, ``q``, ``gyro``, ``z``, ``z_dot``)
        and computes every other signal when first read (see :mod:`controller.trace`
        and :mod:`controller.kernel`): the compiled loop stores only
        :data:`~controller.kernel.RUN_COLUMNS`, the 3 of the 45 that depend on the
        controller's state, into ``out``: an optional C-contiguous float64
        ``(N_RUN, len(inputs))`` buffer (the Trace then views it, and computes its
        other columns from it when they are read: reuse a buffer only once the
        Trace that views it is no longer read).
        """
        if len(inputs) and inputs.t[0] <= self._t_last:
            raise InputError("t", 0, f"time {inputs.t[0]!r} does not follow {self._t_last!r}")
        shape = (N_RUN, len(inputs))
        if out is None:
            out = np.empty(shape)
        elif out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise InputError("out", None, f"expected a C-contiguous float64 array of shape {shape}")
        t, acc, gyro, q, z, z_dot, q_usr, z_usr = (
            _read_only(a)
            for a in (inputs.t, inputs.acc, inputs.gyro, inputs.q, inputs.z, inputs.z_dot,
                      inputs.q_usr, inputs.z_usr)
        )  # fmt: skip
        run_kernel(self._p, self._s, t, acc, gyro, q, _compact(z), _compact(z_dot),
                   _compact(q_usr), _compact(z_usr), out)  # fmt: skip
        if len(inputs):
            self._t_last = float(inputs.t[-1])
        cols = _run_columns(out, self._p, t, acc, gyro, q, z, z_dot, q_usr)
        return Trace.from_columns(cols, self.metadata())


def run(inputs: ControllerInputs, params: ControllerParams | None = None) -> Trace:
    """Open-loop replay of ``inputs`` through a fresh controller."""
    return DeploymentController(params).run(inputs)
