"""Closed-loop simulation throughput, compile time, and the same throw in RotorPy.

Run from the repository root::

    .venv/bin/python benchmarks/bench_sim.py [--rotorpy-python /tmp/rotorpy-venv/bin/python]

Prints (a script, not a test: nothing is asserted):

* the first call's compile time in a fresh process with an empty numba cache,
  and the same first call in a second process that finds the cache;
* closed-loop plant steps per second for one vehicle (``paper-test-1``, 20 s at
  1 kHz = 20 000 RK4 steps with the controller at 200 Hz, sensors and Kalman
  filter), recording every tick and recording nothing;
* vehicle-steps per second for a batch of 1000 throws on 1 thread and on every
  core (``numba.prange``);
* the plant alone on a motors-off throw, and the same motors-off throw in RotorPy
  (PyPI ``rotorpy``, the ``bench`` extra) run in its own virtual environment in
  a subprocess: ``Multirotor.step`` (scipy RK45, its default) for one vehicle
  and ``BatchedMultirotor`` (torch, ``rk4``, one thread) for 1000, with ratios.

Targets (issue 4): one vehicle >= 1M plant steps/s; 1000 vehicles >= 4M
vehicle-steps/s on 2 cores.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

COLD = """
import time, sys
t0 = time.perf_counter()
from controller import ControllerParams
from sim import simulate, simulate_batch
from plant.builtin import paper_test_1
t1 = time.perf_counter()
s = paper_test_1().replace(duration=8.0)
simulate(s, ControllerParams())
t2 = time.perf_counter()
simulate_batch([s, s], ControllerParams())
t3 = time.perf_counter()
print(f"{t1 - t0} {t2 - t1} {t3 - t2}")
"""


def compile_times() -> tuple[list[float], list[float]]:
    """(cold, warm): import, first ``simulate``, first ``simulate_batch`` [s], fresh processes."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(REPO))
        runs = []
        for _ in range(2):
            out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True,
                                 text=True, check=True, cwd=REPO)  # fmt: skip
            runs.append([float(v) for v in out.stdout.split()])
    return runs[0], runs[1]


def best(fn: object, repeat: int = 5) -> float:
    """Best wall time of ``repeat`` calls [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return min(times)


def _packed(scenarios: list[object], params: object) -> tuple[np.ndarray, ...]:
    from plant.params import pack_airframe
    from plant.rng import vehicle_seeds
    from sim.outcome import N_OUT

    air = params.airframe  # type: ignore[attr-defined]
    P = np.stack([params.pack()] * len(scenarios))  # type: ignore[attr-defined]
    PP = np.stack([pack_airframe(air)] * len(scenarios))
    SC = np.stack([s.pack(air) for s in scenarios])  # type: ignore[attr-defined]
    seeds = vehicle_seeds(0, range(len(scenarios)))
    return P, PP, SC, seeds, np.zeros((len(scenarios), N_OUT))


def closed_loop() -> dict[str, float]:
    """Plant steps per second of the closed loop (steps actually executed), one vehicle and 1000.

    The batch is ``paper-test-1`` with the spin drawn around the paper's (yaw
    5-10 rad/s, roll/pitch +-1 rad/s), ``robust`` variant: every throw is flown
    to the end (a crash or divergence stops a throw early, which would flatter a
    count of nominal steps).  Timed: the compiled kernel on packed arrays.
    """
    import numba

    from controller import ControllerParams
    from plant.builtin import paper_test_1
    from sim import kernel as K
    from sim import simulate
    from sim.outcome import O_T_END

    params = ControllerParams(variant="robust")
    s = paper_test_1()
    dt = 1.0 / s.sim.physics_rate
    steps = round(s.duration / dt)
    simulate(s, params)
    out: dict[str, float] = {"steps_per_throw": steps}
    out["one_recording"] = steps / best(lambda: simulate(s, params))
    one = _packed([s], params)
    K.run_batch(*one)
    numba.set_num_threads(1)
    out["one_outcome_only"] = steps / best(lambda: K.run_batch(*one))
    rng = np.random.default_rng(0)
    batch = [
        s.replace(hand=dataclasses.replace(
            s.hand, spin=(*rng.uniform(-1, 1, 2), float(rng.uniform(5, 10)))))
        for _ in range(1000)
    ]  # fmt: skip
    many = _packed(batch, params)
    K.run_batch(*many)
    executed = float(np.round(many[-1][:, O_T_END] / dt).sum())
    out["batch_fraction_flown"] = executed / (1000 * steps)
    out["batch1000_1thread"] = executed / best(lambda: K.run_batch(*many), 2)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    out["threads"] = numba.config.NUMBA_NUM_THREADS
    out["batch1000_all"] = executed / best(lambda: K.run_batch(*many), 3)
    # sweep-like: the hand phase compressed as flightlog sweep does (push at 0.8 s), 5 s
    # throws, so nearly every step is a free-flight step with the full rigid body
    fast = []
    for b in batch:
        hand = dataclasses.replace(b.hand, t_grab=0.2, t_lift=0.5, t_push=0.8)
        fast.append(
            b.replace(duration=5.0, hand=hand, pilot=dataclasses.replace(b.pilot, t_land=100.0))
        )
    sweep = _packed(fast, params)
    K.run_batch(*sweep)
    flown = float(np.round(sweep[-1][:, O_T_END] / dt).sum())
    out["sweep_flight_fraction"] = float(np.mean([(5.0 - b.hand.t_release) / 5.0 for b in fast]))
    out["sweep1000_all"] = flown / best(lambda: K.run_batch(*sweep), 3)
    numba.set_num_threads(1)
    out["sweep1000_1thread"] = flown / best(lambda: K.run_batch(*sweep), 2)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def plant_motors_off(n_steps: int = 20000) -> float:
    """Plant-only RK4 steps per second on a motors-off throw (no controller, no sensors)."""
    from controller import ControllerParams
    from plant import layout as X
    from plant.dynamics import step_many
    from plant.params import pack_airframe

    pp = pack_airframe(ControllerParams().airframe)[None, :]
    cmd = np.zeros((1, 4))

    def run() -> None:
        x = np.zeros((1, X.N_X))
        x[0, X.X_P + 2], x[0, X.X_V], x[0, X.X_V + 2] = 1.6, 3.0, 0.8
        x[0, X.X_Q], x[0, X.X_W + 2] = 1.0, 9.0
        step_many(pp, x, cmd, 0.001, n_steps)  # the compiled loop over rk4_step

    run()
    return n_steps / best(run)


ROTORPY = """
import json, time, copy, sys
import numpy as np
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.vehicles.crazyflie_params import quad_params as base
a = 0.1785
qp = copy.deepcopy(base)
qp.update(mass=0.429, Ixx=2.2376e-3, Iyy=2.9852e-3, Izz=4.8037e-3, k_eta=8.048e-6, k_m=2.423e-7,
          tau_m=0.03, rotor_speed_min=0.0, rotor_speed_max=498.5, k_d=0.0, k_z=0.0,
          rotor_pos={"r1": np.array([a, a, 0.0]), "r2": np.array([a, -a, 0.0]),
                     "r3": np.array([-a, -a, 0.0]), "r4": np.array([-a, a, 0.0])})
x0 = {"x": np.array([0.0, 0.0, 1.6]), "v": np.array([3.0, 0.0, 0.8]),
      "q": np.array([0.0, 0.0, 0.0, 1.0]), "w": np.array([0.0, 0.0, 9.0]),
      "wind": np.zeros(3), "rotor_speeds": np.zeros(4)}
res = {}
veh = Multirotor(qp, initial_state=x0, aero=False)
ctrl = {"cmd_motor_speeds": np.zeros(4)}
n = int(sys.argv[1])
state = copy.deepcopy(x0)
t0 = time.perf_counter()
for _ in range(n):
    state = veh.step(state, ctrl, 0.001)
res["single_steps_per_s"] = n / (time.perf_counter() - t0)
res["single_z_after"] = float(state["x"][2])
try:
    import torch
    from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
    torch.set_num_threads(1)
    N = 1000
    dev = torch.device("cpu")
    params = BatchedMultirotorParams([qp] * N, N, dev)
    xs = {k: torch.tensor(np.tile(v, (N, 1)), dtype=torch.double) for k, v in x0.items()}
    bveh = BatchedMultirotor(params, N, xs, dev, aero=False, integrator="rk4")
    bctrl = {"cmd_motor_speeds": torch.zeros((N, 4), dtype=torch.double)}
    m = int(sys.argv[2])
    st = {k: v.clone() for k, v in xs.items()}
    st = bveh.step(st, bctrl, 0.001)
    t0 = time.perf_counter()
    for _ in range(m):
        st = bveh.step(st, bctrl, 0.001)
    res["batch_vehicle_steps_per_s"] = N * m / (time.perf_counter() - t0)
except ImportError as err:
    res["batch_error"] = f"{err}"
print(json.dumps(res))
"""


def rotorpy(python: str, n_single: int, n_batch: int) -> dict[str, object]:
    """The motors-off throw in RotorPy, in its own interpreter (``python``)."""
    if not Path(python).exists():
        return {"error": f"{python} not found (python3 -m venv /tmp/rotorpy-venv && "
                         "/tmp/rotorpy-venv/bin/pip install rotorpy)"}  # fmt: skip
    proc = subprocess.run([python, "-c", textwrap.dedent(ROTORPY), str(n_single), str(n_batch)],
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    result: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def main() -> int:
    """Run every measurement and print a table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--rotorpy-python", default=os.environ.get("ROTORPY_PYTHON",
                    "/tmp/rotorpy-venv/bin/python"))  # fmt: skip
    ap.add_argument("--rotorpy-steps", type=int, default=2000, help="RotorPy single-vehicle steps")
    ap.add_argument("--rotorpy-batch-steps", type=int, default=100, help="RotorPy batched steps")
    args = ap.parse_args()

    cold, warm = compile_times()
    print("compile (fresh processes, first calls):")
    print(f"  empty cache: import {cold[0]:6.2f} s, first simulate {cold[1]:6.2f} s, "
          f"first simulate_batch {cold[2]:6.2f} s")  # fmt: skip
    print(f"  with cache:  import {warm[0]:6.2f} s, first simulate {warm[1]:6.2f} s, "
          f"first simulate_batch {warm[2]:6.2f} s")  # fmt: skip

    load0 = os.getloadavg()[0]
    cl = closed_loop()
    steps = cl["steps_per_throw"]
    print(f"\n1-minute load average before/after the closed-loop runs: {load0:.2f} / "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (other work on the machine "
          "takes cores from the 2-thread batch)")  # fmt: skip
    print(f"\nclosed loop, paper-test-1 ({steps:.0f} plant steps at 1 kHz, controller 200 Hz):")
    print(f"  1 vehicle, recording every tick   {cl['one_recording'] / 1e6:7.2f} M steps/s  "
          f"({steps / cl['one_recording'] * 1e3:.1f} ms per 20 s throw)")  # fmt: skip
    print(f"  1 vehicle, outcome only           {cl['one_outcome_only'] / 1e6:7.2f} M steps/s"
          "   (target >= 1 M)")  # fmt: skip
    b1 = cl["batch1000_1thread"] / 1e6
    print(f"  1000 vehicles, 1 thread           {b1:7.2f} M vehicle-steps/s"
          f"   ({cl['batch_fraction_flown']:.0%} of the nominal steps flown)")  # fmt: skip
    print(f"  1000 vehicles, {cl['threads']:.0f} threads          "
          f"{cl['batch1000_all'] / 1e6:7.2f} M vehicle-steps/s   (target >= 4 M)")  # fmt: skip
    print(f"  sweep-like 5 s throws ({cl['sweep_flight_fraction']:.0%} of steps in free flight):")
    s1 = cl["sweep1000_1thread"] / 1e6
    print(f"    1000 vehicles, 1 thread         {s1:7.2f} M vehicle-steps/s")
    print(f"    1000 vehicles, {cl['threads']:.0f} threads        "
          f"{cl['sweep1000_all'] / 1e6:7.2f} M vehicle-steps/s")  # fmt: skip

    ours = plant_motors_off()
    rp = rotorpy(args.rotorpy_python, args.rotorpy_steps, args.rotorpy_batch_steps)
    print("\nmotors-off throw (release at 1.6 m, 3 m/s forward, 0.8 m/s up, 9 rad/s yaw), 1 kHz:")
    print(f"  flightlog plant alone, 1 vehicle   {ours / 1e6:9.3f} M steps/s")
    if "error" in rp:
        print(f"  RotorPy: not run: {rp['error']}")
        return 0
    t = args.rotorpy_steps * 0.001
    z_exact = 1.6 + 0.8 * t - 0.5 * 9.81 * t * t
    print(f"  same throw: z after {t:g} s: RotorPy {rp['single_z_after']:.6f} m, "
          f"closed form {z_exact:.6f} m (no ground in this comparison)")  # fmt: skip
    single = float(rp["single_steps_per_s"])  # type: ignore[arg-type]
    print(f"  RotorPy Multirotor (RK45)          {single / 1e6:9.6f} M steps/s   "
          f"ratio plant/RotorPy {ours / single:,.0f}x; closed loop/RotorPy "
          f"{cl['one_outcome_only'] / single:,.0f}x")  # fmt: skip
    if "batch_vehicle_steps_per_s" in rp:
        b = float(rp["batch_vehicle_steps_per_s"])  # type: ignore[arg-type]
        print(f"  RotorPy Batched, 1000, torch 1 thr {b / 1e6:9.4f} M vehicle-steps/s   "
              f"ratio ours (1 thread, closed loop) {cl['batch1000_1thread'] / b:,.0f}x, "
              f"ours ({cl['threads']:.0f} threads) {cl['batch1000_all'] / b:,.0f}x")  # fmt: skip
    else:
        print(f"  RotorPy Batched: not run: {rp.get('batch_error')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
