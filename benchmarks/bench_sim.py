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

Every figure is :mod:`_harness`'s: ``--warmup`` untimed calls, then the median of
``--repeat`` timed calls with min and max; the RotorPy runs get the same warm-up
and repeats inside their own interpreter.  Steps per second count the plant
steps actually executed (``O_T_END`` of each throw's outcome): a throw that
crashes or diverges stops early and is not credited with the steps it skipped.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import Any

import _harness as H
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


def compile_times(repeat: int) -> tuple[list[H.Timing], list[H.Timing]]:
    """(cold, warm) import / first ``simulate`` / first ``simulate_batch`` [s], fresh processes.

    Each cold run gets its own empty numba cache; the warm run is the next process on it.
    """
    names = ("import", "first simulate", "first simulate_batch")
    runs: tuple[list[list[float]], list[list[float]]] = ([], [])
    for _ in range(repeat):
        with H.scratch_cache() as env:
            env["PYTHONPATH"] = str(REPO)
            for which in runs:
                out = subprocess.run([sys.executable, "-c", COLD], env=env, capture_output=True,
                                     text=True, check=True, cwd=REPO)  # fmt: skip
                which.append([float(v) for v in out.stdout.split()])
    cold, warm = (
        [H.from_times(n, [r[i] for r in which]) for i, n in enumerate(names)] for which in runs
    )
    return cold, warm


def timed(fn: Callable[[], object], steps: float, repeat: int, warmup: int) -> H.Timing:
    """The harness's median of ``repeat`` calls after ``warmup``, ``steps`` executed per call."""
    return H.measure(fn, repeat=repeat, warmup=warmup, count=steps, unit="steps")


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


def closed_loop(repeat: int, warmup: int) -> dict[str, Any]:
    """Plant steps per second of the closed loop (steps actually executed), one vehicle and 1000.

    The batch is ``paper-test-1`` with the spin drawn around the paper's (yaw
    5-10 rad/s, roll/pitch +-1 rad/s), ``robust`` variant; the share of the
    nominal steps actually flown is printed beside the rate.  Timed: the
    compiled kernel on packed arrays (``simulate`` for the recording case).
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
    all_threads = numba.config.NUMBA_NUM_THREADS

    def executed(packed: tuple[np.ndarray, ...]) -> float:
        K.run_batch(*packed)  # fills the outcomes (and compiles or loads the cache)
        return float(np.round(packed[-1][:, O_T_END] / dt).sum())

    out: dict[str, Any] = {"steps_per_throw": steps, "threads": all_threads}
    flown_one = round(simulate(s, params).outcome.t_end / dt)
    out["one_fraction_flown"] = flown_one / steps
    out["one_recording"] = timed(lambda: simulate(s, params), flown_one, repeat, warmup)
    one = _packed([s], params)
    numba.set_num_threads(1)
    out["one_outcome_only"] = timed(lambda: K.run_batch(*one), executed(one), repeat, warmup)
    rng = np.random.default_rng(0)
    batch = [
        s.replace(hand=dataclasses.replace(
            s.hand, spin=(*rng.uniform(-1, 1, 2), float(rng.uniform(5, 10)))))
        for _ in range(1000)
    ]  # fmt: skip
    many = _packed(batch, params)
    flown = executed(many)
    out["batch_fraction_flown"] = flown / (1000 * steps)
    out["batch1000_1thread"] = timed(lambda: K.run_batch(*many), flown, repeat, warmup)
    numba.set_num_threads(all_threads)
    out["batch1000_all"] = timed(lambda: K.run_batch(*many), flown, repeat, warmup)
    # sweep-like: the hand phase compressed as flightlog sweep does (push at 0.8 s), 5 s
    # throws, so nearly every step is a free-flight step with the full rigid body
    fast = []
    for b in batch:
        hand = dataclasses.replace(b.hand, t_grab=0.2, t_lift=0.5, t_push=0.8)
        fast.append(
            b.replace(duration=5.0, hand=hand, pilot=dataclasses.replace(b.pilot, t_land=100.0))
        )
    sweep = _packed(fast, params)
    flown = executed(sweep)
    out["sweep_fraction_flown"] = flown / (1000 * round(5.0 / dt))
    out["sweep_flight_fraction"] = float(np.mean([(5.0 - b.hand.t_release) / 5.0 for b in fast]))
    out["sweep1000_all"] = timed(lambda: K.run_batch(*sweep), flown, repeat, warmup)
    numba.set_num_threads(1)
    out["sweep1000_1thread"] = timed(lambda: K.run_batch(*sweep), flown, repeat, warmup)
    numba.set_num_threads(all_threads)
    return out


def plant_motors_off(repeat: int, warmup: int, n_steps: int = 20000) -> H.Timing:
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

    run()  # compile (or load the cache) before the harness's own warm-up
    return timed(run, n_steps, repeat, warmup)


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
n, m, repeat, warmup = (int(v) for v in sys.argv[1:5])
res = {}

def timed(fn):  # the same warm-up and repeats as the flightlog figures (benchmarks/_harness.py)
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times

veh = Multirotor(qp, initial_state=x0, aero=False)
ctrl = {"cmd_motor_speeds": np.zeros(4)}
def single():
    state = copy.deepcopy(x0)
    for _ in range(n):
        state = veh.step(state, ctrl, 0.001)
    res["single_z_after"] = float(state["x"][2])
res["single_times"] = timed(single)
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
    def batched():
        st = {k: v.clone() for k, v in xs.items()}
        for _ in range(m):
            st = bveh.step(st, bctrl, 0.001)
    res["batch_times"] = timed(batched)
except ImportError as err:
    res["batch_error"] = f"{err}"
print(json.dumps(res))
"""


def rotorpy(python: str, n_single: int, n_batch: int, repeat: int, warmup: int) -> dict[str, Any]:
    """The motors-off throw in RotorPy, in its own interpreter (``python``)."""
    if not Path(python).exists():
        return {"error": f"{python} not found (python3 -m venv /tmp/rotorpy-venv && "
                         "/tmp/rotorpy-venv/bin/pip install rotorpy)"}  # fmt: skip
    argv = [str(v) for v in (n_single, n_batch, repeat, warmup)]
    proc = subprocess.run([python, "-c", textwrap.dedent(ROTORPY), *argv],
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    result: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def _mrate(t: H.Timing, what: str = "steps/s") -> str:
    """``median M what [slowest-fastest]``."""
    n = t.count or 0.0
    return f"{t.rate / 1e6:7.2f} M {what} [{n / t.max / 1e6:.2f}-{n / t.min / 1e6:.2f}]"


def main() -> int:
    """Run every measurement and print a table."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--rotorpy-python", default=os.environ.get("ROTORPY_PYTHON",
                    "/tmp/rotorpy-venv/bin/python"))  # fmt: skip
    ap.add_argument("--rotorpy-steps", type=int, default=2000, help="RotorPy single-vehicle steps")
    ap.add_argument("--rotorpy-batch-steps", type=int, default=100, help="RotorPy batched steps")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--compile-repeat", type=int, default=1, help="cold compiles (each ~1 min)")
    args = ap.parse_args()
    with H.session("closed-loop simulation (bench_sim.py)"):
        return report(args)


def report(args: argparse.Namespace) -> int:
    """Every measurement, printed."""
    cold, warm = compile_times(args.compile_repeat)
    print(f"compile (fresh processes, first calls; median of {args.compile_repeat}):")
    print("  empty cache: " + ", ".join(f"{t.name} {t.median:6.2f} s" for t in cold))
    print("  with cache:  " + ", ".join(f"{t.name} {t.median:6.2f} s" for t in warm))

    cl = closed_loop(args.repeat, args.warmup)
    steps = cl["steps_per_throw"]
    print(f"\nclosed loop, paper-test-1 ({steps:.0f} plant steps at 1 kHz, controller 200 Hz); "
          f"median of {args.repeat} after {args.warmup} warm-up [slowest-fastest]:")  # fmt: skip
    one = cl["one_recording"]
    print(f"  1 vehicle, recording every tick   {_mrate(one)}  "
          f"({one.median * 1e3:.1f} ms per 20 s throw, "
          f"{cl['one_fraction_flown']:.0%} of it flown)")  # fmt: skip
    print(f"  1 vehicle, outcome only           {_mrate(cl['one_outcome_only'])}"
          "   (target >= 1 M)")  # fmt: skip
    vs = "vehicle-steps/s"
    print(f"  1000 vehicles, 1 thread           {_mrate(cl['batch1000_1thread'], vs)}"
          f"   ({cl['batch_fraction_flown']:.0%} of the nominal steps flown)")  # fmt: skip
    print(f"  1000 vehicles, {cl['threads']:.0f} threads          "
          f"{_mrate(cl['batch1000_all'], vs)}   (target >= 4 M)")  # fmt: skip
    print(f"  sweep-like 5 s throws ({cl['sweep_flight_fraction']:.0%} of steps in free flight, "
          f"{cl['sweep_fraction_flown']:.0%} of the nominal steps flown):")  # fmt: skip
    print(
        f"    1000 vehicles, 1 thread         {_mrate(cl['sweep1000_1thread'], 'vehicle-steps/s')}"
    )
    print(f"    1000 vehicles, {cl['threads']:.0f} threads        "
          f"{_mrate(cl['sweep1000_all'], 'vehicle-steps/s')}")  # fmt: skip

    ours = plant_motors_off(args.repeat, args.warmup)
    rp = rotorpy(args.rotorpy_python, args.rotorpy_steps, args.rotorpy_batch_steps,
                 args.repeat, args.warmup)  # fmt: skip
    print("\nmotors-off throw (release at 1.6 m, 3 m/s forward, 0.8 m/s up, 9 rad/s yaw), 1 kHz:")
    print(f"  flightlog plant alone, 1 vehicle   {_mrate(ours)}")
    if "error" in rp:
        print(f"  RotorPy: not run: {rp['error']}")
        return 0
    t = args.rotorpy_steps * 0.001
    z_exact = 1.6 + 0.8 * t - 0.5 * 9.81 * t * t
    print(f"  same throw: z after {t:g} s: RotorPy {rp['single_z_after']:.6f} m, "
          f"closed form {z_exact:.6f} m (no ground in this comparison)")  # fmt: skip
    single = H.from_times("RotorPy Multirotor", rp["single_times"], args.rotorpy_steps, "steps")
    print(f"  RotorPy Multirotor (RK45)          {single.rate / 1e6:9.6f} M steps/s   "
          f"ratio plant/RotorPy {ours.rate / single.rate:,.0f}x; closed loop/RotorPy "
          f"{cl['one_outcome_only'].rate / single.rate:,.0f}x")  # fmt: skip
    if "batch_times" in rp:
        b = H.from_times("RotorPy batched", rp["batch_times"], 1000 * args.rotorpy_batch_steps)
        one_thread, every = cl["batch1000_1thread"].rate / b.rate, cl["batch1000_all"].rate / b.rate
        print(f"  RotorPy Batched, 1000, torch 1 thr {b.rate / 1e6:9.4f} M vehicle-steps/s   "
              f"ratio ours (1 thread, closed loop) {one_thread:,.0f}x, "
              f"ours ({cl['threads']:.0f} threads) {every:,.0f}x")  # fmt: skip
    else:
        print(f"  RotorPy Batched: not run: {rp.get('batch_error')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
