"""Regenerate the simulated sample throws, in every format, with their golden Traces.

Run from the repository root::

    .venv/bin/python sample_logs/make_samples.py            # all
    .venv/bin/python sample_logs/make_samples.py --check    # sizes and replay == golden only

For each throw NAME (``paper-test-1``, ``paper-test-2``, ``failed-low-release``):

* ``NAME.toml``: the scenario flown (the built-in of that name with its quiet
  phases shortened, see :func:`sample_scenario`), so
  ``flightlog simulate sample_logs/NAME.toml --variant short-blend --out X``
  reproduces the log exactly;
* ``NAME.mcap``, ``NAME.bag``, ``NAME.csv``, ``NAME.ros2/`` (sqlite3 storage) and
  ``NAME.ros2-mcap/`` (mcap storage): the same throw in each format;
* ``NAME.golden.parquet``: the Trace of an open-loop replay of ``NAME.mcap``
  through the default controller (variant ``paper``, Table I, ardrone2,
  fl-air), which is what ``flightlog golden check`` replays with.  The throws
  were *flown* with variant ``short-blend``; replaying with
  ``--variant short-blend`` reproduces the closed-loop controller exactly.

``synthetic-throw.csv`` (kinematic, used by the README's command) is not
touched.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from controller import ControllerParams  # noqa: E402
from controller.errors import FlightlogWarning  # noqa: E402
from flightlog.replay import replay  # noqa: E402
from flightlog.to_log import result_to_log  # noqa: E402
from flightlog.trace_io import read_trace, write_trace  # noqa: E402
from flightlog.writers import write_log  # noqa: E402
from plant.builtin import BUILTIN  # noqa: E402
from plant.scenario import Scenario  # noqa: E402
from sim import simulate  # noqa: E402

VARIANT = "short-blend"
"""The paper variant as written tips over a vehicle whose attitude has a negative
scalar part while q_usr is the identity (see tests/sim/test_paper_timeline.py);
short-blend is the smallest documented departure that recovers these throws."""
SEED = 0
TRUTH_RATE = 25.0
FORMATS = {  # suffix -> writer
    ".mcap": "mcap",
    ".bag": "bag",
    ".csv": "csv",
    ".ros2": "ros2bag-zstd",  # message compression keeps the bags under 2 MB
    ".ros2-mcap": "ros2bag-mcap-zstd",
}
LIMIT = 2_000_000


def sample_scenario(name: str) -> Scenario:
    """The built-in ``name`` with its quiet phases shortened (grab at 0.5 s, lift 1.5 s).

    The push, spin, release height and everything after the release are the
    built-in's; the pilot lands 3.5 s (test 1) or 5 s (test 2) after the
    release.  Shorter logs keep the uncompressed ROS 2 bags small.
    """
    s = BUILTIN[name]()
    hand = dataclasses.replace(s.hand, t_grab=0.5, t_lift=1.5, t_push=2.2)
    t_rel = hand.t_release
    tail = {"paper-test-1": (3.5, 6.0), "paper-test-2": (5.0, 7.5)}.get(name, (1.0, 1.5))
    pilot = dataclasses.replace(s.pilot, t_land=t_rel + tail[0])
    return s.replace(hand=hand, pilot=pilot, duration=t_rel + tail[1])


def size(path: Path) -> int:
    """Bytes of a file or of a directory's files."""
    if path.is_dir():
        return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
    return path.stat().st_size


def make(name: str, params: ControllerParams) -> None:
    """Simulate ``name`` with ``params`` and write every format, the TOML and the golden."""
    scenario = sample_scenario(name)
    scenario.to_toml(HERE / f"{name}.toml")
    result = simulate(scenario, params, seed=SEED)
    log = result_to_log(result, controller=False, truth_rate=TRUTH_RATE)
    for suffix, fmt in FORMATS.items():
        out = HERE / f"{name}{suffix}"
        if out.is_dir():
            shutil.rmtree(out)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FlightlogWarning)  # CSV: no place for truth
            write_log(log, out, fmt)
    golden = replay(HERE / f"{name}.mcap", ControllerParams()).trace
    write_trace(golden, HERE / f"{name}.golden.parquet")
    print(f"{name}: {result.outcome.summary().splitlines()[0]}")


def check(name: str) -> bool:
    """Sizes, and every format's replay (default controller) equal to the golden."""
    golden = read_trace(HERE / f"{name}.golden.parquet")
    ok = True
    for suffix in FORMATS:
        path = HERE / f"{name}{suffix}"
        trace = replay(path, ControllerParams()).trace
        diff = float(np.nanmax(np.abs(trace.data - golden.data)))
        n = size(path)
        flag = "ok" if n < LIMIT else "OVER 2 MB"
        print(f"  {path.name:32s} {n / 1e6:6.2f} MB {flag:9s} replay - golden: {diff:.2e}")
        ok = ok and diff < 1e-6
    return ok


def main() -> int:
    """Regenerate (or with --check only verify) every sample throw."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--check", action="store_true", help="only verify sizes and goldens")
    args = ap.parse_args()
    params = ControllerParams(variant=VARIANT)
    ok = True
    for name in BUILTIN:
        if not args.check:
            make(name, params)
        ok = check(name) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
