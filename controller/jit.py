"""Typed wrapper around numba's ``njit``, with the compiled-code cache kept per user.

The controller and the plant are written once, as plain Python functions on
floats and tuples, and compiled with numba so that the same code serves a
single ``step`` call, a 3.6 M-sample open-loop replay and a batch of 1000
simulated vehicles.  Every kernel is compiled through :func:`jit` (or
:func:`parallel_jit`), lazily: a command compiles only the kernels it calls,
each for one signature.

Where the compiled code is kept
-------------------------------
numba's own default is a ``__pycache__`` beside the sources, which puts
compiled files into ``site-packages`` (left behind by ``pip uninstall``, where
they shadow a later editable install as namespace packages) or into the source
tree.  This module points numba at a per-user cache directory instead
(:func:`cache_directory`): ``$NUMBA_CACHE_DIR`` when set, else the platform's
convention (``$XDG_CACHE_HOME/flightlog/numba``, by default
``~/.cache/flightlog/numba`` on Linux; ``~/Library/Caches/flightlog/numba`` on
macOS; ``%LOCALAPPDATA%\\flightlog\\Cache\\numba`` on Windows).  When that
directory cannot be created or written, the kernels are compiled in memory for
the run, and :data:`CACHE` says why (the command line prints it as one warning
line).  Inside that directory each version of the kernels' sources has its own
folder (:func:`sources_digest`), so an upgrade or an edit never runs a stale
kernel; the folders of other versions are pruned past a few
(:mod:`controller.kernel_cache`, ``flightlog cache info|clean``).  Set
``NUMBA_DISABLE_JIT=1`` to run everything as plain Python (slow, but debuggable).

First-run notice
----------------
Compiling takes seconds, once per machine.  :func:`set_compile_listener`
installs an object told when the first of this package's kernels starts
compiling in this process and when that compilation ends (the command line
shows one line, with a spinner on a terminal).
"""

from __future__ import annotations

import hashlib
import os
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar, cast

import numba
from numba.core import event as _event

from controller.kernel_cache import mark_used, prune

F = TypeVar("F", bound=Callable[..., Any])

PACKAGES = ("controller", "plant", "sim", "flightlog")
"""Modules whose kernels count for the compile notice."""


def cache_directory(environ: dict[str, str] | None = None, platform: str | None = None) -> Path:
    """The per-user directory for compiled kernels (see the module docstring)."""
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    if env.get("NUMBA_CACHE_DIR"):
        return Path(env["NUMBA_CACHE_DIR"])
    try:
        home = Path(env.get("HOME") or env.get("USERPROFILE") or Path.home())
    except RuntimeError:  # no home directory at all: a per-user folder in the temp dir
        uid = os.getuid() if hasattr(os, "getuid") else 0
        home = Path(tempfile.gettempdir()) / f"flightlog-{uid}"
    if plat.startswith("win"):
        base = Path(env.get("LOCALAPPDATA") or home / "AppData" / "Local")
        return base / "flightlog" / "Cache" / "numba"
    if plat == "darwin":
        return home / "Library" / "Caches" / "flightlog" / "numba"
    xdg = env.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else home / ".cache"  # XDG: relative paths are ignored
    return base / "flightlog" / "numba"


@dataclass(frozen=True)
class CacheStatus:
    """Where compiled code is kept, or why it cannot be (``error``: the OS's reason)."""

    path: Path
    error: str | None = None

    @property
    def enabled(self) -> bool:
        """True when compiled kernels are written to and read from :attr:`path`."""
        return self.error is None

    def describe(self) -> str:
        """One line for a user: where the cache is, or why compiled code is not kept."""
        if self.error is None:
            return f"compiled kernels are cached in {self.path}"
        return (
            f"cannot keep compiled kernels in {self.path}: {self.error}; compiling them for "
            "this run only (set NUMBA_CACHE_DIR to a writable folder)"
        )


def _prepare_cache(path: Path) -> CacheStatus:
    """Create ``path`` and prove it writable (what numba's own locator would check)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError as err:
        reason = err.strerror or type(err).__name__
        return CacheStatus(path, reason[:1].lower() + reason[1:])
    return CacheStatus(path)


KERNEL_PACKAGES = ("controller", "plant", "sim")
"""Packages hashed whole into :func:`sources_digest` (pure numerics: kernels call across files)."""


def sources_digest(root: Path | None = None) -> str:
    """A digest of every source a compiled kernel can depend on, with numba's version.

    numba checks a cached kernel only against the timestamp of the file that defines
    it, not against the files of the functions it calls and inlines: after an upgrade
    that changed ``plant/dynamics.py`` alone, ``sim/kernel.py``'s cached closed loop
    would still run the old plant.  Keying the cache folder by the contents of all of
    :data:`KERNEL_PACKAGES` and of every ``flightlog`` module that compiles kernels
    (those that import this module) makes any change of them a fresh cache.  Reading
    the sources costs a few milliseconds per process.
    """
    top = Path(__file__).resolve().parents[1] if root is None else root
    files = [f for pkg in KERNEL_PACKAGES for f in (top / pkg).rglob("*.py")]
    files += [f for f in (top / "flightlog").rglob("*.py") if b"controller.jit" in f.read_bytes()]
    h = hashlib.sha256(f"numba {numba.__version__}".encode())
    for f in sorted(files):
        h.update(f.relative_to(top).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


CACHE = _prepare_cache(cache_directory() / sources_digest())
"""The cache this process uses (decided once, before any kernel is decorated): a folder
per version of the kernels' sources under :func:`cache_directory`."""

if CACHE.enabled:
    # numba reads this when a cached function is decorated; every kernel is decorated
    # after this module is imported, so none of them falls back to ``__pycache__``
    numba.config.CACHE_DIR = str(CACHE.path)  # type: ignore[attr-defined]
    mark_used(CACHE.path)
    prune(CACHE.path.parent, CACHE.path)  # stale versions' folders, past a few


def use_cache_dir() -> None:
    """Point numba at :data:`CACHE` again, just before a kernel is decorated.

    numba picks a function's cache folder when it is decorated, from ``config.CACHE_DIR``,
    and reloads its whole config from the environment whenever a ``NUMBA_*`` variable
    changes (a Dask worker's ``NUMBA_NUM_THREADS``), which resets ``CACHE_DIR`` to its
    default, ``__pycache__`` beside the sources: a module imported after that (the bound
    of :mod:`plant.bound`, imported when a sweep first needs it) would cache there."""
    if CACHE.enabled:
        numba.config.CACHE_DIR = str(CACHE.path)  # type: ignore[attr-defined]


def jit(fn: F) -> F:
    """Compile ``fn`` in nopython mode, cached in :data:`CACHE`, keeping its type."""
    use_cache_dir()
    return cast(F, numba.njit(cache=CACHE.enabled, error_model="numpy")(fn))


def parallel_jit(fn: F) -> F:
    """:func:`jit` with ``parallel=True`` (``numba.prange`` loops over vehicles)."""
    use_cache_dir()
    return cast(F, numba.njit(cache=CACHE.enabled, parallel=True, error_model="numpy")(fn))


class CompileListener(Protocol):
    """Told when this package's kernels start and stop compiling in this process."""

    def started(self, cache: CacheStatus) -> None:
        """The first kernel started compiling (a cache miss)."""
        ...

    def finished(self, seconds: float) -> None:
        """That compilation (with everything it pulled in) ended after ``seconds``."""
        ...


class _Watcher(_event.Listener):  # type: ignore[misc]
    """numba's compile events, folded into one start and one end per outermost kernel."""

    def __init__(self) -> None:
        self.listener: CompileListener | None = None
        self.depth = 0
        self.t0 = 0.0

    def on_start(self, event: Any) -> None:
        self.depth += 1
        if self.depth != 1 or self.listener is None:
            return
        module = getattr(getattr(event.data.get("dispatcher"), "py_func", None), "__module__", "")
        if str(module).split(".")[0] not in PACKAGES:
            return
        self.t0 = time.perf_counter()
        self.listener.started(CACHE)

    def on_end(self, event: Any) -> None:
        self.depth -= 1
        if self.depth == 0 and self.t0 and self.listener is not None:
            self.listener.finished(time.perf_counter() - self.t0)
        if self.depth == 0:
            self.t0 = 0.0


_WATCHER = _Watcher()
_event.register("numba:compile", _WATCHER)  # type: ignore[no-untyped-call]


def set_compile_listener(listener: CompileListener | None) -> CompileListener | None:
    """Install ``listener`` (None: none); returns the one it replaces."""
    old = _WATCHER.listener
    _WATCHER.listener = listener
    return old
