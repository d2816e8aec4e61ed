"""The simulated quadrotor (plant): pure numerics, imports nothing from flightlog or cli.

* :mod:`plant.dynamics`: the rigid body of the paper's (4) with four rotors, ESCs
  and drag, fixed-step RK4 (:func:`~plant.dynamics.rk4_step`, batched
  :func:`~plant.dynamics.step_many`);
* :mod:`plant.sensors`: IMU, attitude estimate, ultrasonic altimeter, altitude
  Kalman filter; :mod:`plant.rng`: per-vehicle counter-based noise;
* :mod:`plant.ground`: resting, landing, crashing;
* :mod:`plant.hand`: the thrower's hand and the pilot, as functions of time;
* :mod:`plant.scenario`, :mod:`plant.builtin`: throw scenarios (TOML, built-ins);
* :mod:`plant.params`, :mod:`plant.layout`: the packed arrays the kernels use.

The closed loop (plant + controller) is :mod:`sim`.
"""

from plant.builtin import BUILTIN, failed_low_release, load_scenario, paper_test_1, paper_test_2
from plant.params import pack_airframe, pack_batch
from plant.rng import vehicle_seeds
from plant.scenario import Ground, Hand, JoystickKey, Pilot, Scenario, Sensors, SimSettings

__all__ = [
    "BUILTIN",
    "Ground",
    "Hand",
    "JoystickKey",
    "Pilot",
    "Scenario",
    "Sensors",
    "SimSettings",
    "failed_low_release",
    "load_scenario",
    "pack_airframe",
    "pack_batch",
    "paper_test_1",
    "paper_test_2",
    "vehicle_seeds",
]
