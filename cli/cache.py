"""``flightlog cache info|clean``: where the compiled kernels live, and removing old ones."""

from __future__ import annotations

import argparse
import json
import time

from controller import jit
from controller.kernel_cache import GRACE, KEEP_STALE, KernelFolder, kernel_folders, remove

EPILOG = f"""\
The first run of a version of flightlog compiles its numba kernels into a folder of
the per-user cache named by a digest of the kernels' sources ($NUMBA_CACHE_DIR when
set, else $XDG_CACHE_HOME/flightlog/numba, ~/.cache/flightlog/numba by default).
Every upgrade or edit of the kernels starts a new folder; the old ones (about 40 MB
each once every kernel has been compiled) are removed on their own past the
{KEEP_STALE} most recently used, once unused for {GRACE / 3600:g} h.  'clean' removes
every folder but the current one now (a run of another flightlog version that is
still going would compile again, nothing else).
"""


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``cache`` parser."""
    p = sub.add_parser(
        "cache",
        help="where the compiled kernels are cached, how big; remove old versions' folders",
        description="The per-user cache of compiled numba kernels.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = actions.add_parser(
        "info", help="the cache folder, its digest folders (current and stale) and their sizes"
    )
    info.add_argument("--json", action="store_true", help="print it as JSON")
    info.set_defaults(func=run_info)
    clean = actions.add_parser("clean", help="remove every digest folder but the current one")
    clean.set_defaults(func=run_clean)


def _mb(size: int) -> str:
    return f"{size / 1e6:.1f} MB"


def _row(f: KernelFolder) -> str:
    when = time.strftime("%Y-%m-%d %H:%M", time.localtime(f.last_used))
    kind = "current" if f.current else "stale"
    return f"  {f.digest}  {kind:<7}  {_mb(f.size):>9}  {f.files:>5} files  last used {when}"


def run_info(args: argparse.Namespace) -> int:
    """Execute ``cache info``."""
    cache = jit.CACHE
    root = cache.path.parent
    folders = kernel_folders(root, cache.path)
    if args.json:
        doc = {
            "root": str(root),
            "current": str(cache.path),
            "enabled": cache.enabled,
            "error": cache.error,
            "folders": [
                {
                    "digest": f.digest,
                    "current": f.current,
                    "bytes": f.size,
                    "files": f.files,
                    "last_used_unix": f.last_used,
                }
                for f in folders
            ],
            "total_bytes": sum(f.size for f in folders),
        }
        print(json.dumps(doc, indent=2))
        return 0
    print(cache.describe())
    print(f"{root}: {len(folders)} folder(s), {_mb(sum(f.size for f in folders))}")
    for f in folders:
        print(_row(f))
    if not any(f.current for f in folders):
        print(f"  {cache.path.name}  current  (nothing compiled yet)")
    return 0


def run_clean(args: argparse.Namespace) -> int:
    """Execute ``cache clean``."""
    cache = jit.CACHE
    stale = [f for f in kernel_folders(cache.path.parent, cache.path) if not f.current]
    gone = remove(stale)
    for f in gone:
        print(f"removed {f.path} ({_mb(f.size)})")
    print(f"freed {_mb(sum(f.size for f in gone))}; kept the current {cache.path}")
    kept = [f for f in stale if f not in gone]
    if kept:
        print(f"could not remove {len(kept)} folder(s): {', '.join(str(f.path) for f in kept)}")
        return 1
    return 0
