"""The numbers behind the default's handover gate (issue 20, item 4), printed.

Run from the repository root (a few minutes on two cores)::

    .venv/bin/python sample_logs/sweeps/gate_decision.py

1. ``gate.toml``: 400 throws with the ESC start-up drawn over 0.1-1.0 s and the rotors'
   time constant over 15-30 ms, each flown by the default (gated) and by the ungated
   ``paper-errata``: on how many does the ungated recover in flight (gamma_R >= 0.5
   after the release, no crash) and the default not?
2. knocked in the hand: ``paper-test-1`` variations (grabbed at 2 s, tilt, spin and height
   drawn) with the same hardware draws, knocked once while held still (a 0.1 s horizontal
   jolt of 15-40 m/s^2 that latches gamma_mu, so the motors run in the hand from then on),
   then thrown: how often gamma_R reaches 0.5 before the release (it must not), and how
   many are recovered after it, with the gate and without;
3. the real recordings: does gamma_R reach 0.5 before the first launch?

"safe" below means recovered (gamma_R >= 0.5 after the release) with no crash.
"""

from __future__ import annotations

import dataclasses
import os
import sys
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))

from controller import ControllerParams  # noqa: E402
from controller.errors import FlightlogWarning  # noqa: E402
from controller.params import DEFAULT_VARIANT  # noqa: E402
from flightlog.importers import ImportOptions  # noqa: E402
from flightlog.run.replay import replay  # noqa: E402
from flightlog.sweep.chunk import run_chunk  # noqa: E402
from flightlog.sweep.load import load_spec  # noqa: E402
from plant.builtin import paper_test_1  # noqa: E402
from sim.runner import outcomes, simulate_batch  # noqa: E402

NAMES = ["paper-errata", DEFAULT_VARIANT]


def in_flight() -> pd.DataFrame:
    """Part 1: the sweep, run inline."""
    spec = load_spec(HERE / "gate.toml")
    table = pd.concat([run_chunk(spec, k) for k in range(spec.n_chunks)], ignore_index=True)
    table["safe"] = table["recovered"] & ~table["crashed"]
    by = {c: g.set_index("throw") for c, g in table.groupby("contender", sort=False)}
    ungated = by["errata"]
    rows = []
    for label, g in by.items():
        lost = ungated["safe"] & ~g["safe"]
        fast = g["esc_startup"] < 0.3
        rows.append(
            {
                "variant": label,
                "throws": len(g),
                "safe [%]": 100 * g["safe"].mean(),
                "safe, ESC < 0.3 s [%]": 100 * g["safe"][fast].mean(),
                "crashed [%]": 100 * g["crashed"].mean(),
                "not recovered, no crash [%]": 100 * (~g["recovered"] & ~g["crashed"]).mean(),
                "ungated safe, this not": int(lost.sum()),
                "median recovery [s]": g["time_to_recover"][g["safe"]].median(),
            }
        )
    return pd.DataFrame(rows)


def knocked(n: int = 200, seed: int = 21) -> pd.DataFrame:
    """Part 2: knocked while held, then thrown, on drawn hardware."""
    rng = np.random.default_rng(seed)
    base = paper_test_1()
    scs, airs = [], []
    for _ in range(n):
        tilt = np.radians(rng.uniform(0.0, 30.0))
        axis = rng.normal(size=2)
        axis /= np.linalg.norm(axis)
        q = (np.cos(tilt / 2), *(np.sin(tilt / 2) * axis), 0.0)
        hand = dataclasses.replace(
            base.hand,
            t_grab=2.0,
            hold_attitude=tuple(float(c) for c in q),
            spin=(rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-10.0, 10.0)),
            release_height=rng.uniform(1.6, 2.4),
        )
        held = hand.t_grab + hand.t_lift
        hand = dataclasses.replace(
            hand,
            jolt_time=rng.uniform(held, hand.t_release - hand.spin_time - 0.2),
            jolt_acc=rng.uniform(15.0, 40.0),
        )
        scs.append(base.replace(hand=hand, duration=12.0))
        airs.append((rng.uniform(0.1, 1.0), rng.uniform(0.015, 0.03)))
    rows = []
    for name in NAMES:
        params = ControllerParams(variant=name)
        frames = [
            dataclasses.replace(params.airframe, esc_startup=e, tau_motor=tm) for e, tm in airs
        ]
        ps = [params.replace(airframe=a) for a in frames]
        res = outcomes(simulate_batch(scs, ps, seed=seed, plant_airframes=frames))
        early = [o.t_handover is not None and o.t_handover < o.t_release for o in res]
        safe = [o.recovered and not o.crashed and not e for o, e in zip(res, early, strict=True)]
        rows.append(
            {
                "variant": name,
                "knocked throws": len(res),
                "gamma_R >= 0.5 in the hand [%]": 100 * np.mean(early),
                "safe after the release [%]": 100 * np.mean(safe),
                "crashed [%]": 100 * np.mean([o.crashed for o in res]),
            }
        )
    return pd.DataFrame(rows)


def real_logs() -> pd.DataFrame:
    """Part 3: open-loop replays of the real recordings."""
    root = Path(os.environ.get("FLIGHTLOG_REAL_LOGS", REPO / ".." / "shared" / "real_logs"))
    ansfl = ImportOptions(mapping=REPO / "sample_logs" / "maps" / "ansfl.toml", progress=False)
    logs = {
        "ardrone_imu.bag": (root / "ardrone_imu.bag", ImportOptions(progress=False)),
        "test.ulg": (root / "test.ulg", ImportOptions(progress=False)),
        "sample.ulg": (root / "sample.ulg", ImportOptions(progress=False)),
        "ansfl path 1": (root / "ansfl_vertical_path_1" / "IMU_1.csv", ansfl),
        "ansfl path 7": (root / "ansfl_vertical_path_7" / "IMU_1.csv", ansfl),
    }
    rows = []
    for label, (path, opts) in logs.items():
        if not path.exists():
            print(f"  (skipped {label}: {path} not found)")
            continue
        for name in NAMES:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", FlightlogWarning)
                tr = replay(path, ControllerParams(variant=name), options=opts).trace
            t = tr.time
            launch = t[tr["gamma_mu"] >= 0.5]
            handed = t[tr["gamma_R"] >= 0.5]
            t_launch = float(launch[0]) if len(launch) else None
            t_handed = float(handed[0]) if len(handed) else None
            row = {
                "log": label,
                "variant": name,
                "first launch [s]": t_launch,
                "first gamma_R >= 0.5 [s]": t_handed,
                "before the launch": t_handed is not None
                and (t_launch is None or t_handed < t_launch),
            }
            if label == "ardrone_imu.bag":
                k = int(np.searchsorted(t, 21.4))
                row["gamma_R at the real drop (21.4 s)"] = float(tr["gamma_R"][k])
            rows.append(row)
    return pd.DataFrame(rows)


def main() -> int:
    """Print the three comparisons."""
    fmt = {"float_format": lambda v: f"{v:.3g}", "index": False}
    print("1. in flight (sample_logs/sweeps/gate.toml)")
    print(in_flight().to_string(**fmt))
    print("\n2. knocked while held, then thrown (ESC 0.1-1.0 s, tau_motor 15-30 ms)")
    print(knocked().to_string(**fmt))
    print("\n3. real recordings, open-loop replay")
    print(real_logs().to_string(**fmt))
    return 0


if __name__ == "__main__":
    sys.exit(main())
