"""A simulation seeded from a recorded throw: the hand phase is the log, the flight the plant.

The log's streams are aligned causally onto the simulation's controller clock
(:func:`flightlog.log.align.controller_inputs` at ``controller_rate``), replayed
open loop to find the release, and handed to the compiled runner:

* before the release every controller tick is fed the *logged* sample (IMU,
  attitude, altitude when the log has it), while the plant's rotors answer the
  controller's commands through the ESC model, exactly as in a simulated throw;
* the release is the start of the first free fall (gamma_a < 0.5) after the
  launch (gamma_mu >= 0.5) in that open-loop replay;
* from the release on the plant flies from the logged state: attitude and
  body rate from the log; height and vertical speed from the log's altitude
  stream where it has one (else ``release_height`` and 0); no horizontal
  position or velocity can be known from an IMU alone, so they start at 0
  (documented limitation).

Times in the result are seconds from the log's first IMU sample.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from controller import ControllerParams, DeploymentController, Trace
from controller.errors import InputError
from controller.params import Airframe
from flightlog.errors import naming_log
from flightlog.log.align import controller_inputs
from flightlog.log.types import FlightLog
from plant import layout as X
from plant.builtin import paper_test_1
from plant.scenario import Scenario
from sim import kernel as K
from sim.runner import SimResult, _metadata, _result, run_packed


def find_release(trace: Trace) -> int:
    """Tick index of the release: the first free fall after the first launch."""
    t_launch = trace.events.t_launch
    if t_launch is None:
        raise InputError(
            "imu", None, "no launch (gamma_mu >= 0.5) in the log: nothing to seed from"
        )
    t = trace.time
    g_a = trace["gamma_a"]
    after = np.flatnonzero((t >= t_launch) & (g_a < 0.5))
    if not len(after):
        raise InputError("imu", None, f"no free fall after the launch at {t_launch:.3f} s")
    return int(after[0])


def simulate_log(
    log: FlightLog,
    params: ControllerParams | None = None,
    scenario: Scenario | None = None,
    seed: int = 0,
    flight_time: float = 10.0,
    release_height: float = 1.5,
    plant_airframe: Airframe | None = None,
) -> SimResult:
    """Fly the plant from a recorded throw's release for ``flight_time`` seconds.

    ``scenario`` supplies the sensors, ground, pilot and step sizes (default
    ``paper-test-1``'s); its hand is ignored.  The pilot's landing is moved
    past the end unless it falls after the release.
    """
    params = params if params is not None else ControllerParams()
    plant = plant_airframe if plant_airframe is not None else params.airframe
    base = scenario if scenario is not None else paper_test_1()
    # not the built-in throw any more: its pilot, sensors and clock, the log's hand
    base = base.replace(name=f"{base.name}, seeded from {Path(log.metadata.source).name}")
    with naming_log(log.metadata.source, "cannot be flown closed-loop"):
        inputs, _ = controller_inputs(log, rate=base.sim.controller_rate)
        opened = DeploymentController(params).run(inputs)
        k_rel = find_release(opened)
    dt_ctrl = 1.0 / base.sim.controller_rate
    t_rel = k_rel * dt_ctrl
    z = float(inputs.z[k_rel]) if math.isfinite(inputs.z[k_rel]) else release_height
    zd = float(inputs.z_dot[k_rel]) if math.isfinite(inputs.z_dot[k_rel]) else 0.0
    duration = t_rel + flight_time
    sc = base.replace(duration=max(duration, base.hand.t_release + dt_ctrl)).pack(plant)
    sc[X.SC_DURATION] = duration
    sc[X.SC_FROM_LOG] = 1.0
    sc[X.SC_T_RELEASE] = t_rel
    if sc[X.SC_T_LAND] <= t_rel:
        sc[X.SC_T_LAND] = duration + 1.0
    rel = np.zeros(X.N_X)
    rel[X.X_P + 2] = z
    rel[X.X_V + 2] = zd
    rel[X.X_Q : X.X_Q + 4] = inputs.q[k_rel]
    rel[X.X_W : X.X_W + 3] = inputs.gyro[k_rel]
    sc[X.SC_REL_X : X.SC_REL_X + X.N_X] = rel
    ov = np.zeros((k_rel, K.N_OV))
    ov[:, 0:3] = inputs.acc[:k_rel]
    ov[:, 3:6] = inputs.gyro[:k_rel]
    ov[:, 6:10] = inputs.q[:k_rel]
    ov[:, 10] = inputs.z[:k_rel]
    ov[:, 11] = inputs.z_dot[:k_rel]
    rows, rec, out = run_packed(params, plant, sc, seed, ov)
    meta = _metadata(base, params, seed, plant)
    meta.update({"mode": "closed-loop, seeded from a log", "source": log.metadata.source,
                 "t_release_from_log": t_rel})  # fmt: skip
    if not math.isfinite(inputs.z[k_rel]):
        meta["assumptions"] = [
            f"the log has no altitude at the release ({t_rel:.3f} s): the plant starts at "
            f"{release_height:g} m (release_height) with vertical speed "
            f"{zd:g} m/s, so impact and recovery height are assumed, not measured"
        ]
    return _result(rows, rec, out, meta, base, params, seed, plant)
