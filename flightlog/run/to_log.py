"""A simulated throw as a :class:`~flightlog.log.types.FlightLog` that replays like a flown one.

Streams, all stamped at the controller ticks (200 Hz by default):

* ``imu``: the accelerometer and gyro samples the controller was fed (the
  IMU's latest sample at each tick; with the default rates every tick has a
  fresh one);
* ``attitude``: the attitude estimate it was fed (the true attitude, plus the
  scenario's ``sensors.attitude_noise``, 0 by default: the AR.Drone's onboard
  estimator is not modelled);
* ``altitude``: the Kalman filter's ``z``, ``z_dot`` it was fed;
* ``pilot``: ``q_usr``, ``z_usr``;
* ``controller``: the controller's own outputs, Trace column names;
* ``truth``: the plant's true state (``x, y, z, vx, vy, vz, q_*, w_*``), rotor
  speeds, the phase, the raw sonar range and the true specific force.

The metadata records the controller that flew it (``extra["provenance"]``:
variant, parameter digest and values, scenario, seed; :mod:`flightlog.log.provenance`),
which every writer keeps and every importer reads back.

Open-loop replay of the written file therefore feeds the controller exactly
what it saw in closed loop and reproduces its Trace (to the precision the
format keeps: bit for bit in CSV, nanosecond-rounded time in the ROS formats).
"""

from __future__ import annotations

from controller.layout import TRACE_COLUMNS
from flightlog.log import provenance
from flightlog.log.types import FlightLog, LogMetadata, make_stream
from sim.runner import SimResult

TRUTH_COLUMNS = {
    "x": "x", "y": "y", "z": "z", "vx": "vx", "vy": "vy", "vz": "vz",
    "q_w": "q_w", "q_x": "q_x", "q_y": "q_y", "q_z": "q_z",
    "w_x": "w_x", "w_y": "w_y", "w_z": "w_z",
    "rotor_1": "rotor_1", "rotor_2": "rotor_2", "rotor_3": "rotor_3", "rotor_4": "rotor_4",
    "phase": "phase", "sonar": "sonar", "sf_x": "sf_x", "sf_y": "sf_y", "sf_z": "sf_z",
}  # fmt: skip
"""Truth stream column -> recorded plant column."""


def result_to_log(
    result: SimResult, controller: bool = True, truth_rate: float | None = None
) -> FlightLog:
    """The streams of ``result`` (see the module docstring), with the outcome in the metadata.

    ``controller=False`` leaves the controller stream out (a golden Trace beside
    the log holds the same signals); ``truth_rate`` [Hz] decimates the truth
    stream (default: every tick).
    """
    tr = result.trace
    t = tr.time
    streams = {
        "imu": make_stream(
            t,
            acc_x=result["acc_x"], acc_y=result["acc_y"], acc_z=result["acc_z"],
            gyro_x=tr["gyro_x"], gyro_y=tr["gyro_y"], gyro_z=tr["gyro_z"],
        ),
        "attitude": make_stream(t, q_w=tr["q_w"], q_x=tr["q_x"], q_y=tr["q_y"], q_z=tr["q_z"]),
        "altitude": make_stream(t, z=tr["z"], z_dot=tr["z_dot"]),
        "pilot": make_stream(
            t,
            q_usr_w=result["q_usr_w"], q_usr_x=result["q_usr_x"],
            q_usr_y=result["q_usr_y"], q_usr_z=result["q_usr_z"], z_usr=result["z_usr"],
        ),
        "controller": make_stream(t, **{c: tr[c] for c in TRACE_COLUMNS if c != "t"}),
        "truth": make_stream(t, **{k: result[v] for k, v in TRUTH_COLUMNS.items()}),
    }  # fmt: skip
    if not controller:
        del streams["controller"]
    if truth_rate is not None:
        rate = result.scenario.sim.controller_rate
        every = max(1, round(rate / truth_rate))
        streams["truth"] = streams["truth"].iloc[::every].reset_index(drop=True)
    meta = LogMetadata(
        source=f"simulation:{result.scenario.name}",
        format="simulation",
        topic_map={role: f"simulated {role}" for role in streams},
        conversions=[],
        time_source="log",
        start_ns=0,
        extra={
            "scenario": result.scenario.to_mapping(),
            "seed": result.seed,
            "variant": result.params.variant,
            "scaling": result.params.actuator_scaling.name,
            "params": result.params.to_mapping(),
            "plant_airframe": result.airframe.name,
            "outcome": result.outcome.to_dict(),
            provenance.KEY: provenance.record(
                result.params, result.scenario.name, result.seed, result.airframe.name
            ),
        },
    )
    return FlightLog(streams=streams, metadata=meta)


__all__ = ["TRUTH_COLUMNS", "result_to_log"]
