"""A numba without the undocumented ``_nrt`` option (issue 26): the leaf kernels compile
with the runtime, with one warning, instead of every closed-loop kernel failing.

The future numba is simulated by removing the option from numba's CPU target options in a
fresh interpreter, before flightlog is imported: numba itself then rejects ``_nrt`` as it
would if a release dropped it (checked first, so the test would notice if the simulation
stopped simulating anything).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

from tests.hostile.harness import REPO

DROP_NRT = (
    "from numba.core.cpu import CPUTargetOptions\n"
    "for base in CPUTargetOptions.__mro__:\n"
    "    if '_nrt' in vars(base):\n"
    "        delattr(base, '_nrt')\n"
)


def _python(code: str, drop: bool, cache: Path) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter (``drop``: a numba without ``_nrt``) with its own
    kernel cache folder (numba's cache index does not key on the runtime option)."""
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_CACHE_DIR": str(cache)}
    script = cache.with_suffix(".py")  # a file: numba caches kernels of files only
    script.write_text((DROP_NRT if drop else "") + textwrap.dedent(code))
    return subprocess.run(
        [sys.executable, "-W", "default", str(script)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
        check=False,
    )


def test_the_installed_numba_takes_the_option() -> None:
    from plant.leaf import NRT_OFF

    assert NRT_OFF  # the fast path is the one in use; a numba that breaks it fails here


def test_without_the_option_numba_itself_refuses_it(tmp_path: Path) -> None:
    code = """
        import numba
        try:
            numba.njit(_nrt=False)(lambda x: x + 1.0)(1.0)
        except KeyError as err:
            print("refused:", err)
        """
    proc = _python(code, drop=True, cache=tmp_path / "a")
    assert "refused: \"Unrecognized options: {'_nrt'}" in proc.stdout, proc.stderr
    assert "refused" not in _python(code, drop=False, cache=tmp_path / "b").stdout


LEAF = """
    import warnings
    import numpy as np
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        import plant.leaf
        from controller.jit import jit

        @plant.leaf.leaf_jit
        def scale_into(out, a, k):  # a leaf: writes an array its caller owns
            for i in range(a.shape[0]):
                out[i] = k * a[i]

        @plant.leaf.leaf_jit
        def norm(a):  # creates no array (a leaf must not)
            s = 0.0
            for i in range(a.shape[0]):
                s += a[i] * a[i]
            return np.sqrt(s)

        @jit
        def caller(n):  # allocates (needs the runtime), calls the leaves
            a = np.arange(n) * 0.5
            out = np.empty(n)
            scale_into(out, a, 3.0)
            return out, norm(out)

        out, s = caller(5)
    print("NRT_OFF", plant.leaf.NRT_OFF)
    print("WARNINGS", sum("_nrt" in str(w.message) for w in seen))
    print("RESULT", out.tolist(), repr(s))
    """


def test_without_the_option_leaf_kernels_compile_with_the_runtime(tmp_path: Path) -> None:
    """Leaf kernels called from a compiled caller, as the plant's are: with the option they
    compile without the runtime; without it, with the runtime and exactly one warning, and
    the same numbers (the runtime changes reference counting, not arithmetic)."""
    fast = _python(LEAF, drop=False, cache=tmp_path / "fast")
    slow = _python(LEAF, drop=True, cache=tmp_path / "slow")
    assert fast.returncode == 0, fast.stderr
    assert slow.returncode == 0, slow.stderr
    assert "NRT_OFF True" in fast.stdout and "WARNINGS 0" in fast.stdout
    assert "NRT_OFF False" in slow.stdout and "WARNINGS 1" in slow.stdout
    expect = [3.0 * 0.5 * i for i in range(5)]
    result = f"RESULT {expect} {sum(v * v for v in expect) ** 0.5!r}"
    assert result in fast.stdout and result in slow.stdout
