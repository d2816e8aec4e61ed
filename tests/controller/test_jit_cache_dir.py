"""A kernel decorated after numba reloaded its config still caches in the per-user folder."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]

SCRIPT = """
import os
import numba
import controller.jit
os.environ["NUMBA_NUM_THREADS"] = "1"  # what a Dask worker's environment does
@numba.njit
def f(x):
    return x + 1
f(1)  # a compile: numba reloads its config from the environment, CACHE_DIR resets
assert numba.config.CACHE_DIR == ""
import plant.bound as b  # decorated after the reload (a sweep imports it when needed)
print(b.best_case._cache._cache_path)
"""


def test_a_kernel_decorated_after_a_config_reload_caches_per_user(tmp_path: Path) -> None:
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "XDG_CACHE_HOME": str(tmp_path)}
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], cwd=REPO, env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().startswith(str(tmp_path / "flightlog" / "numba")), out.stdout
