"""Closed-loop simulation from Python: one throw with everything recorded, or a batch of outcomes.

>>> from controller import ControllerParams
>>> from plant import load_scenario
>>> from sim import simulate
>>> params = ControllerParams()   # paper-errata-gated, Table I, ardrone2, fl-air
>>> result = simulate(load_scenario("paper-test-1"), params)
>>> result.outcome.recovered, round(result.trace.events.t_recovered, 3)
(True, 8.725)

The controller is :func:`controller.kernel.step_kernel`, the tick behind
:class:`controller.DeploymentController` and open-loop replay, or, given
``contender=``, a throw-mode contender of :mod:`sim.contenders` (ArduPilot's
Throw mode, PX4's throw launch) on the same plant and sensors::

    simulate(scenario, contender=ArduPilotThrow(), gps=True)

the plant is :mod:`plant`.  The controller's airframe is also the plant's unless
``plant_airframe`` is given (a sweep perturbs the real vehicle, not what the
controller believes about it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from controller import ControllerParams, Trace
from controller import layout as L
from controller.params import Airframe
from plant import layout as X
from plant.params import pack_airframe
from plant.rng import vehicle_seeds
from plant.scenario import Scenario
from sim import kernel as K
from sim.contenders import STAGE_NAMES, Gps, Strategy, paper_vector
from sim.contenders import layout as CL
from sim.outcome import N_OUT, O_N_TICKS, Outcome

FloatArray = npt.NDArray[np.float64]

PLANT_COLUMNS: tuple[str, ...] = (
    "x", "y", "z", "vx", "vy", "vz", "q_w", "q_x", "q_y", "q_z", "w_x", "w_y", "w_z",
    "rotor_1", "rotor_2", "rotor_3", "rotor_4", "phase",
    "acc_x", "acc_y", "acc_z", "q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr",
    "sonar", "sf_x", "sf_y", "sf_z",
)  # fmt: skip
"""Names of the recorded plant row (:data:`sim.kernel.N_REC` values per tick):
true position [m], velocity [m/s], attitude, body rate [rad/s], rotor speeds
[rad/s], phase (:mod:`plant.layout` ``PHASE_*``), then what the controller was
fed besides the Trace's own columns (accelerometer sample [m/s^2], pilot
references), the sonar sample [m] (NaN: no echo) and the true specific force."""
assert len(PLANT_COLUMNS) == K.N_REC


@dataclass
class SimResult:
    """One simulated throw: the controller's Trace, the plant's rows and the outcome.

    Attributes
    ----------
    trace : every controller signal per tick (``metadata["mode"] = "closed-loop"``).
    plant : ``(n_ticks, N_REC)`` recorded plant rows, named by :data:`PLANT_COLUMNS`.
    outcome : what the throw came to.
    scenario, params, seed : what was run.
    contender : the throw-mode strategy that flew (None: the paper's controller),
        ``gps`` whether it had GPS fixes, ``nav`` its recorded rows (stage,
        estimates, targets; :data:`sim.contenders.CREC_COLUMNS`), empty otherwise.
    """

    trace: Trace
    plant: FloatArray
    outcome: Outcome
    scenario: Scenario
    params: ControllerParams
    seed: int
    airframe: Airframe = field(default_factory=Airframe)
    contender: Strategy | None = None
    gps: bool = False
    nav: FloatArray = field(default_factory=lambda: np.zeros((0, CL.N_CREC)))

    def stage_changes(self) -> list[tuple[float, int, str]]:
        """``(t, stage code, stage name)`` at the first tick and each change of a contender."""
        if self.contender is None or not len(self.nav):
            return []
        names = STAGE_NAMES[self.contender.name]
        st = np.rint(self.nav[:, CL.R_STAGE]).astype(int)
        k = np.flatnonzero(np.r_[True, st[1:] != st[:-1]])
        t = self.trace.time
        return [(float(t[i]), int(st[i]), names.get(int(st[i]), str(st[i]))) for i in k]

    def plant_frame(self) -> pd.DataFrame:
        """The plant rows as a DataFrame, ``t`` first."""
        df = pd.DataFrame(self.plant, columns=list(PLANT_COLUMNS))
        df.insert(0, "t", self.trace.time)
        return df

    def __getitem__(self, name: str) -> FloatArray:
        """A plant column by name (``"z"`` is the *true* height; the Trace has the filtered one)."""
        return self.plant[:, PLANT_COLUMNS.index(name)]


def _n_ticks(sc: FloatArray) -> int:
    n_steps = round(sc[X.SC_DURATION] / sc[X.SC_DT])
    return int(n_steps // int(sc[X.SC_N_CTRL]) + 1)


def _metadata(
    scenario: Scenario, params: ControllerParams, seed: int, plant: Airframe
) -> dict[str, Any]:
    return {
        "mode": "closed-loop",
        "scenario": scenario.to_mapping(),
        "seed": seed,
        "params": params.to_mapping(),
        "plant_airframe": plant.name,
        "scaling": params.actuator_scaling.name,
        "variant": params.variant,
    }


def run_packed(
    params: ControllerParams,
    plant: Airframe,
    sc: FloatArray,
    seed: int,
    overrides: FloatArray | None = None,
    cp: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Run one packed scenario recording everything: ``(trace rows, plant rows, outcome)``.

    ``cp``: a contender vector (default: the paper's controller); its recorded
    rows are then :func:`run_contender`'s.
    """
    rows, rec, _, out = run_contender(params, plant, sc, seed, overrides, cp)
    return rows, rec, out


def run_contender(
    params: ControllerParams,
    plant: Airframe,
    sc: FloatArray,
    seed: int,
    overrides: FloatArray | None = None,
    cp: FloatArray | None = None,
    index: int = 0,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """:func:`run_packed` with the contender rows too: ``(trace, plant, contender, outcome)``.

    The noise stream is throw ``index`` of ``seed`` (a sweep's throw replays exactly).
    """
    n = _n_ticks(sc)
    rows = np.zeros((n, L.N_COLS))
    rec = np.zeros((n, K.N_REC))
    crec = np.zeros((n, CL.N_CREC))
    out = np.zeros(N_OUT)
    ov = np.zeros((0, K.N_OV)) if overrides is None else np.ascontiguousarray(overrides)
    # the paper's controller flies the kernel compiled without the contenders (run_vehicle)
    paper = cp is None or cp[CL.CP_KIND] == CL.KIND_PAPER
    s = vehicle_seeds(seed, [index])[0]
    K.run_vehicle(params.pack(), pack_airframe(plant), sc, None if paper else cp, s, ov, rows, rec,
                  crec, out)  # fmt: skip
    k = int(out[O_N_TICKS])
    return rows[:k], rec[:k], crec[:k], out


def simulate(
    scenario: Scenario,
    params: ControllerParams | None = None,
    seed: int = 0,
    plant_airframe: Airframe | None = None,
    contender: Strategy | None = None,
    gps: bool = True,
    gps_receiver: Gps | None = None,
) -> SimResult:
    """Simulate one throw closed loop, recording every tick.

    ``contender``: fly a throw-mode strategy (:mod:`sim.contenders`) instead of the
    paper's controller (whose ``params`` still give the airframe and the recovery
    test), with GPS fixes (``gps``, receiver ``gps_receiver``) or without.
    """
    params = params if params is not None else ControllerParams()
    plant = plant_airframe if plant_airframe is not None else params.airframe
    plant = scenario.airframe.apply(plant)  # the scenario's [airframe]: its ESCs and rotors
    if scenario.airframe.apply(params.airframe) is not params.airframe:
        params = params.replace(airframe=scenario.airframe.apply(params.airframe))
    cp = None if contender is None else contender.pack(gps, gps_receiver)
    rows, rec, crec, out = run_contender(params, plant, scenario.pack(plant), seed, cp=cp)
    meta = _metadata(scenario, params, seed, plant)
    if contender is not None:
        from sim.contenders import strategy_mapping

        meta.update(contender=strategy_mapping(contender), gps=gps, mode="closed-loop")
    res = _result(rows, rec, out, meta, scenario, params, seed, plant)
    if contender is not None:
        from sim.contenders import applicable

        res.contender, res.gps, res.nav = contender, gps, crec
        if cp is not None and not applicable(cp):
            res.outcome = replace(res.outcome, applicable=False)
    return res


def _result(rows: FloatArray, rec: FloatArray, out: FloatArray, meta: dict[str, Any],
            scenario: Scenario, params: ControllerParams, seed: int,
            plant: Airframe) -> SimResult:  # fmt: skip
    """A :class:`SimResult` whose Trace knows what the ground did (from the plant)."""
    outcome = Outcome.from_vector(out)
    trace = Trace.from_array(rows, {**meta, "diverged": outcome.diverged})
    trace = trace.with_ground(outcome.ground(trace.time, rec[:, PLANT_COLUMNS.index("phase")]))
    return SimResult(trace, rec, outcome, scenario, params, seed, plant)


def _broadcast(x: Any, n: int) -> list[Any]:
    if isinstance(x, Sequence) and not isinstance(x, str):
        if len(x) != n:
            raise ValueError(f"expected {n} entries, got {len(x)}")
        return list(x)
    return [x] * n


def simulate_batch(
    scenarios: Scenario | Sequence[Scenario],
    params: ControllerParams | Sequence[ControllerParams] | None = None,
    seed: int = 0,
    indices: Sequence[int] | None = None,
    plant_airframes: Airframe | Sequence[Airframe] | None = None,
    contender: Strategy | None = None,
    gps: bool | Sequence[bool] = True,
) -> FloatArray:
    """Outcomes of N throws, run in parallel without per-tick records: ``(N, N_OUT)``.

    Throw ``i`` draws its noise from ``SeedSequence([seed, indices[i]])`` (default
    ``indices = range(N)``), so its outcome does not depend on the batch it is in.
    ``contender`` (one for the batch) flies instead of the paper's controller,
    ``gps`` per throw or for all.  Read a row with :meth:`Outcome.from_vector`.
    """
    given = (scenarios, params, plant_airframes, indices)
    lengths = [len(x) for x in given if isinstance(x, Sequence)]
    n = lengths[0] if lengths else 1
    scs = _broadcast(scenarios, n)
    ps = _broadcast(params if params is not None else ControllerParams(), n)
    air = _broadcast(plant_airframes, n)
    idx = list(indices) if indices is not None else list(range(n))
    plants = [
        s.airframe.apply(a if a is not None else p.airframe)
        for a, p, s in zip(air, ps, scs, strict=True)
    ]
    ps = [
        p if s.airframe.apply(p.airframe) is p.airframe
        else p.replace(airframe=s.airframe.apply(p.airframe))
        for p, s in zip(ps, scs, strict=True)
    ]  # fmt: skip
    P = np.stack([p.pack() for p in ps])
    PP = np.stack([pack_airframe(a) for a in plants])
    SC = np.stack([s.pack(a) for s, a in zip(scs, plants, strict=True)])
    out = np.zeros((n, N_OUT))
    if contender is None:
        CP = np.stack([paper_vector()] * n)
    else:
        CP = np.stack([contender.pack(bool(g)) for g in _broadcast(gps, n)])
    K.run_batch(P, PP, SC, vehicle_seeds(seed, idx), out, CP)
    return out


def outcomes(table: FloatArray) -> list[Outcome]:
    """Each row of :func:`simulate_batch`'s table as an :class:`Outcome`."""
    return [Outcome.from_vector(row) for row in table]
