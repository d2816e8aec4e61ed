"""Regenerate the simulated sample throws, in every format, with their golden Traces.

Run from the repository root::

    .venv/bin/python sample_logs/make_samples.py            # all
    .venv/bin/python sample_logs/make_samples.py --check    # sizes and replay == golden only

For each throw NAME (``paper-test-1``, ``paper-test-2``, ``failed-low-release``):

* ``NAME.toml``: the scenario flown (the built-in of that name, ended soon
  after the landing, see :func:`sample_scenario`), so
  ``flightlog simulate sample_logs/NAME.toml --out X`` reproduces the log exactly;
* ``NAME.mcap``, ``NAME.bag``, ``NAME.csv``, ``NAME.ros2/`` (sqlite3 storage) and
  ``NAME.ros2-mcap/`` (mcap storage): the same throw in each format;
* ``NAME.golden.parquet``: the Trace of an open-loop replay of ``NAME.mcap``
  through the default controller (variant ``paper-errata-gated``, Table I,
  ardrone2, fl-air), which is what ``flightlog golden check`` replays with.  The
  throws were *flown* by that same controller (every log records it: its
  provenance), so the golden is also the closed loop's own controller output.

``synthetic-throw.csv`` (kinematic, used by the README's command) is not
touched.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from controller import TRACE_COLUMNS, ControllerParams  # noqa: E402
from controller.errors import FlightlogWarning  # noqa: E402
from flightlog.run.replay import replay  # noqa: E402
from flightlog.run.to_log import result_to_log  # noqa: E402
from flightlog.run.trace_io import read_trace, write_trace  # noqa: E402
from flightlog.writers import write_log  # noqa: E402
from plant.builtin import BUILTIN  # noqa: E402
from plant.scenario import Scenario  # noqa: E402
from sim import simulate  # noqa: E402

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
    """The built-in ``name`` on its own timeline, ended 0.9 s after the pilot's landing reset.

    The paper's throws land and reset at about 17 s; 18 s of log keeps the ROS 2
    bags under 2 MB.  ``failed-low-release`` is the built-in as it is.
    """
    s = BUILTIN[name]()
    return s.replace(duration=18.0) if name.startswith("paper-test") else s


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
        d = np.nanmax(np.abs(trace.data - golden.data), axis=0)
        rotor = np.array([c.startswith("omega_") for c in TRACE_COLUMNS])
        diff, rotors = float(d[~rotor].max()), float(d[rotor].max())
        n = size(path)
        flag = "ok" if n < LIMIT else "OVER 2 MB"
        print(
            f"  {path.name:32s} {n / 1e6:6.2f} MB {flag:9s} replay - golden: {diff:.2e}"
            f" (rotor speeds {rotors:.1e})"
        )
        # a rotor held at zero thrust turns 1e-16 N of rounding into ~1e-6 rad/s (sqrt)
        ok = ok and n < LIMIT and diff < 1e-6 and rotors < 1e-4
    return ok


def main() -> int:
    """Regenerate (or with --check only verify) every sample throw."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--check", action="store_true", help="only verify sizes and goldens")
    args = ap.parse_args()
    params = ControllerParams()  # the default every entry point uses
    ok = True
    for name in BUILTIN:
        if not args.check:
            make(name, params)
        ok = check(name) and ok
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
