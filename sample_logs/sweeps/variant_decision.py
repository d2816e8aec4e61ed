"""The numbers behind the default variant (issue 10, item 1): three comparisons, printed.

Run from the repository root (about a minute on two cores)::

    .venv/bin/python sample_logs/sweeps/variant_decision.py

1. ``variants.toml``: the recovery envelope, 2000 random throws flown by every
   variant of :data:`controller.params.VARIANTS`;
2. handled throws: ``paper-test-1`` (grabbed at 2 s) with its spin, tilt and
   height drawn at random, each flown twice, once as is and once with a knock while
   it is held still
   (:class:`plant.scenario.Hand` ``jolt_*``: a 0.1 s horizontal jolt of 15-40
   m/s^2, the kind of handling spike that latches gamma_mu before the throw);
3. the real recordings (``../shared/real_logs`` or ``$FLIGHTLOG_REAL_LOGS``):
   does gamma_R reach 0.5 before the first launch, and what does the AR.Drone's
   real drop at 21.4 s meet?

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
from controller.params import VARIANTS  # noqa: E402
from flightlog.importers import ImportOptions  # noqa: E402
from flightlog.run.replay import replay  # noqa: E402
from flightlog.sweep.chunk import run_chunk  # noqa: E402
from flightlog.sweep.load import load_spec  # noqa: E402
from plant.builtin import paper_test_1  # noqa: E402
from sim.runner import outcomes, simulate_batch  # noqa: E402

NAMES = ["paper", "paper-errata", "gated-handover", "paper-errata-gated"]
"""The four variants of :data:`controller.params.VARIANTS` (no aliases), the default last."""
assert set(NAMES) <= set(VARIANTS)


def envelope() -> pd.DataFrame:
    """Part 1: the envelope sweep, run inline."""
    spec = load_spec(HERE / "variants.toml")
    table = pd.concat([run_chunk(spec, k) for k in range(spec.n_chunks)], ignore_index=True)
    table["safe"] = table["recovered"] & ~table["crashed"]
    rows = []
    for label, g in table.groupby("contender", sort=False):
        ok = g[g["safe"]]
        rows.append(
            {
                "variant": label,
                "throws": len(g),
                "safe [%]": 100 * g["safe"].mean(),
                "crashed [%]": 100 * g["crashed"].mean(),
                "median recovery [s]": ok["time_to_recover"].median(),
                "p90 recovery [s]": ok["time_to_recover"].quantile(0.9),
            }
        )
    out = pd.DataFrame(rows)
    base = table[table["contender"] == "paper-errata"].set_index("throw")["safe"]
    gated = table[table["contender"] == "paper-errata-gated"].set_index("throw")["safe"]
    out.attrs["gate_only"] = int((gated & ~base).sum())
    out.attrs["no_gate_only"] = int((base & ~gated).sum())
    return out


def handled_throws(n: int = 400, seed: int = 11) -> pd.DataFrame:
    """Part 2: paper-test-1 variations, each without and with a knock while held."""
    rng = np.random.default_rng(seed)
    base = paper_test_1()
    plain, knocked = [], []
    h0 = base.hand
    for _ in range(n):
        tilt = np.radians(rng.uniform(0.0, 30.0))
        axis = rng.normal(size=2)
        axis /= np.linalg.norm(axis)
        q = (np.cos(tilt / 2), *(np.sin(tilt / 2) * axis), 0.0)
        hand = dataclasses.replace(
            h0,
            t_grab=2.0,  # held from 3.5 s, so a knock can come 0.2-2.2 s before the spin-up
            hold_attitude=tuple(float(c) for c in q),
            spin=(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(4.0, 10.0)),
            release_height=rng.uniform(1.6, 2.4),
        )
        held = hand.t_grab + hand.t_lift
        knock = dataclasses.replace(
            hand,
            jolt_time=rng.uniform(held, hand.t_release - hand.spin_time - 0.2),
            jolt_acc=rng.uniform(15.0, 40.0),
        )
        plain.append(base.replace(hand=hand, duration=12.0))
        knocked.append(base.replace(hand=knock, duration=12.0))
    rows = []
    for name in NAMES:
        params = ControllerParams(variant=name)
        for label, scs in (("as thrown", plain), ("knocked first", knocked)):
            res = outcomes(simulate_batch(scs, params, seed=seed))
            safe = [o.recovered and not o.crashed for o in res]
            early = [o.t_handover is not None and o.t_handover < o.t_release for o in res]
            ttr = [o.time_to_recovery for o, s in zip(res, safe, strict=True) if s]
            rows.append(
                {
                    "variant": name,
                    "throws": label,
                    "n": len(res),
                    "safe [%]": 100 * np.mean(safe),
                    "crashed [%]": 100 * np.mean([o.crashed for o in res]),
                    "gamma_R >= 0.5 in the hand [%]": 100 * np.mean(early),
                    "median recovery [s]": float(np.median(ttr)) if ttr else np.nan,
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
            t = tr.time  # from the raw switches (the events drop a handover before launch)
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
    print("1. envelope (sample_logs/sweeps/variants.toml)")
    env = envelope()
    print(env.to_string(**fmt))
    print(
        f"   throws safe with the gate (paper-errata-gated) but not without it "
        f"(paper-errata): {env.attrs['gate_only']}; the reverse: {env.attrs['no_gate_only']}"
    )
    print("\n2. paper-test-1 variations, as thrown and knocked while held")
    print(handled_throws().to_string(**fmt))
    print("\n3. real recordings, open-loop replay")
    print(real_logs().to_string(**fmt))
    return 0


if __name__ == "__main__":
    sys.exit(main())
