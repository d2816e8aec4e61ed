"""The folders of compiled kernels under the per-user cache: what is there, and pruning.

:mod:`controller.jit` keeps each version of the kernels' sources in its own folder
``CACHE_ROOT/DIGEST`` (16 hex digits, :func:`controller.jit.sources_digest`), so every
upgrade, every checkout of another branch and every edit of a kernel leaves the previous
folder behind (about 40 MB once every kernel has been compiled).  Each process marks
its own folder as used (:data:`MARKER`, touched when the cache is prepared), and
:func:`prune` removes, on its own, the stale folders beyond the :data:`KEEP_STALE` most
recently used, but never one used within :data:`GRACE` (another version's process may
still be running on it: numba writes into its folder whenever it compiles).
``flightlog cache info`` lists the folders; ``flightlog cache clean`` removes every stale
one at once.

Only folders that are flightlog's are ever removed: a 16-hex-digit name holding nothing
but numba's cache files (``*.nbi``, ``*.nbc``) and the marker, since
``$NUMBA_CACHE_DIR`` may name a folder other programs share.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import time
from dataclasses import dataclass
from pathlib import Path

MARKER = ".flightlog-kernels"
"""File in each digest folder; its modification time is the folder's last use."""
KEEP_STALE = 3
"""Stale folders kept (the most recently used) when pruning on its own."""
GRACE = 24 * 3600.0
"""[s] A folder used within this long is never pruned on its own."""

_DIGEST = re.compile(r"[0-9a-f]{16}")
_NUMBA_FILES = (".nbi", ".nbc")


@dataclass(frozen=True)
class KernelFolder:
    """One digest folder of the cache."""

    path: Path
    files: int
    """numba's files in it (index and data)."""
    size: int
    """[B] total of those files."""
    last_used: float
    """[s since the epoch] the marker's modification time, else the newest file's."""
    current: bool

    @property
    def digest(self) -> str:
        return self.path.name


def _ours(folder: Path) -> tuple[int, int, float] | None:
    """(files, bytes, last use) of a folder of flightlog's kernels, None for anything else."""
    if not (_DIGEST.fullmatch(folder.name) and folder.is_dir() and not folder.is_symlink()):
        return None
    files = size = 0
    newest = 0.0
    marker: float | None = None
    try:
        for entry in folder.rglob("*"):
            if entry.is_dir() and not entry.is_symlink():
                continue
            if entry.name != MARKER and (entry.is_symlink() or entry.suffix not in _NUMBA_FILES):
                return None  # something numba did not write: not ours to touch
            st = entry.stat()
            if entry.name == MARKER:
                marker = st.st_mtime if entry.parent == folder else marker
                continue
            files += 1
            size += st.st_size
            newest = max(newest, st.st_mtime)
        last = marker if marker is not None else max(newest, folder.stat().st_mtime)
    except OSError:
        return None
    return files, size, last


def kernel_folders(root: Path, current: Path | None = None) -> list[KernelFolder]:
    """flightlog's digest folders under ``root``, the most recently used first."""
    try:
        entries = list(root.iterdir())
    except OSError:
        return []
    out = []
    for folder in entries:
        found = _ours(folder)
        if found is not None:
            files, size, last = found
            out.append(KernelFolder(folder, files, size, last, folder == current))
    return sorted(out, key=lambda f: (not f.current, -f.last_used))


def mark_used(folder: Path) -> None:
    """Touch ``folder``'s marker (its last use is now)."""
    with contextlib.suppress(OSError):  # an unwritable cache is disabled anyway (controller.jit)
        (folder / MARKER).touch()


def remove(folders: list[KernelFolder]) -> list[KernelFolder]:
    """Remove ``folders``; the ones that went (a folder another process holds open on a
    platform that refuses to delete it stays)."""
    gone = []
    for f in folders:
        try:
            shutil.rmtree(f.path)
        except OSError:
            continue
        gone.append(f)
    return gone


def stale_to_prune(
    folders: list[KernelFolder], now: float | None = None, keep: int = KEEP_STALE
) -> list[KernelFolder]:
    """The stale folders :func:`prune` removes: past the ``keep`` most recently used, and
    unused for :data:`GRACE`."""
    t = time.time() if now is None else now
    stale = [f for f in folders if not f.current]
    return [f for f in stale[keep:] if t - f.last_used > GRACE]


def _may_be_stale(folder: Path, now: float) -> bool:
    """Whether ``folder`` may be past :data:`GRACE`, from one ``stat`` of its marker.

    True when the marker is older, or is not a file (then only the files tell its age).
    """
    try:
        st = (folder / MARKER).stat()
    except OSError:
        return True
    return not stat.S_ISREG(st.st_mode) or now - st.st_mtime > GRACE


def prune(root: Path, current: Path) -> list[KernelFolder]:
    """Remove the stale folders of :func:`stale_to_prune` under ``root``; what was removed.

    Cheap when there is nothing to do: one directory listing, and one ``stat`` per digest
    folder when there are more than a few.  Only when one of them may be past
    :data:`GRACE` are the folders' files scanned (:func:`kernel_folders`): on a
    developer's machine, with a folder per checkout used today, that scan was some
    80 ms of every command.
    """
    try:
        names = [n for n in os.listdir(root) if _DIGEST.fullmatch(n)]
    except OSError:
        return []
    if len(names) <= KEEP_STALE + 1:
        return []
    now = time.time()
    if not any(_may_be_stale(root / n, now) for n in names if root / n != current):
        return []
    return remove(stale_to_prune(kernel_folders(root, current), now))
