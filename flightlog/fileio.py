"""The one policy for paths: what may be read, what may be written, and how.

Inputs
    :func:`check_input` admits only a regular file (or, where a log is read,
    a directory such as a ROS 2 bag): a FIFO would block forever, ``/dev/zero``
    would be read until memory runs out.  :func:`read_text` reads a small text
    input (a TOML map, parameters, a sweep file) with a size bound and UTF-8
    decoding, every failure a :class:`~flightlog.errors.InputFileError` naming
    the file.

Outputs
    :func:`check_outputs` runs before any work: an output is never one of the
    run's inputs, never holds one, never lies inside one; a file output has
    the right suffix, is not a folder and replaces an existing file only with
    ``force``; a folder output (a report, a sweep, a ROS 2 bag) replaces an
    existing folder only with ``force`` and only when flightlog wrote it
    (:data:`MARKER` inside it, or a ROS 2 bag with flightlog's roles); the
    current folder, its parents, the home folder and ``/`` are never outputs.

Writing
    :func:`atomic_path` and :func:`atomic_dir` write under a temporary name
    beside the destination, ``.NAME.flightlog-PID-XXXX.tmp``, and rename it
    into place on success, so an interrupted run never leaves a half-written
    output; the OS's and the libraries' I/O errors (``OSError``, sqlite's
    "database or disk is full") become :class:`~flightlog.errors.OutputError`
    naming the output.  Each output is claimed by one run at a time
    (:mod:`flightlog.claims`): a second writer is refused.  A run that was
    killed leaves its temporary behind; the next write of the same output
    removes such leftovers when the process
    named in them is gone (:func:`remove_stale_temps`), and nothing else.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import sqlite3
import stat
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from flightlog.claims import alive, claim, release
from flightlog.errors import InputFileError, OutputError

MARKER = ".flightlog"
"""The file in every folder flightlog writes; ``--force`` replaces only such folders."""

MARKER_TEXT = "written by flightlog; 'flightlog ... --force' may replace this folder\n"

TEXT_LIMIT = 16 << 20
"""[B] the largest text input (TOML map, parameters, scenario, sweep file) read."""

_TEMP = re.compile(r"^\.(?P<name>.+)\.flightlog-(?P<pid>\d+)-[^./]+\.tmp$")


def _kind(mode: int) -> str:
    """'a FIFO', 'a character device', ... for a non-regular file's mode."""
    for test, name in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a directory"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def _reason(err: BaseException) -> str:
    """The OS's words for ``err`` (``permission denied``), else its own text."""
    if isinstance(err, OSError) and err.strerror:
        return err.strerror[:1].lower() + err.strerror[1:]
    return str(err) or type(err).__name__


# ----------------------------------------------------------------------------- inputs


def check_input(path: Path, what: str = "input", directory: bool = False) -> Path:
    """Refuse an input that is missing, unreadable, or not a regular file.

    ``directory``: a directory is admitted too (a ROS 2 bag, a folder of logs).
    Symbolic links are followed (a loop is an error).  Returns ``path``.
    """
    try:
        st = os.stat(path)
    except OSError as err:
        raise InputFileError(path, what, _reason(err)) from None
    if stat.S_ISDIR(st.st_mode):
        if not directory:
            raise InputFileError(path, what, "is a directory, not a file")
    elif not stat.S_ISREG(st.st_mode):
        raise InputFileError(path, what, f"is {_kind(st.st_mode)}, not a regular file")
    if not os.access(path, os.R_OK):
        raise InputFileError(path, what, "permission denied")
    return path


def read_text(path: Path, what: str, limit: int = TEXT_LIMIT) -> str:
    """The UTF-8 text of a small input file (see :func:`check_input`), at most ``limit`` bytes."""
    check_input(path, what)
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as err:
        raise InputFileError(path, what, _reason(err)) from None
    if len(data) > limit:
        raise InputFileError(path, what, f"is larger than {limit >> 20} MiB; not a {what}")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputFileError(path, what, f"is not UTF-8 text (byte {err.start})") from None


# ----------------------------------------------------------------------------- outputs


@dataclass(frozen=True)
class Output:
    """One output a command will write, checked by :func:`check_outputs` before any work.

    ``flag`` names it in messages (``--report``); ``folder``: a directory output;
    ``suffixes``: the file names accepted (lower case, ``""`` for none);
    ``sidecars``: files written beside it (a CSV Trace's ``.json``).
    """

    path: Path
    flag: str
    folder: bool = False
    force: bool = False
    suffixes: tuple[str, ...] = ()
    sidecars: tuple[Path, ...] = ()


def _resolved(path: Path) -> Path:
    try:
        return path.resolve()
    except RuntimeError:  # Python 3.11 reports a symlink loop so
        raise OutputError(path, "too many levels of symbolic links (a symlink loop)") from None
    except OSError as err:
        raise OutputError(path, _reason(err)) from None


def _inside(child: Path, parent: Path) -> bool:
    return child == parent or parent in child.parents


def flightlog_made(folder: Path) -> bool:
    """True when ``folder`` was written by flightlog (its marker, or a bag with its roles)."""
    if (folder / MARKER).is_file():
        return True
    meta = folder / "metadata.yaml"
    try:
        return meta.is_file() and "flightlog.roles" in meta.read_text(errors="replace")
    except OSError:
        return False


def _check_special(out: Output, target: Path) -> None:
    """A folder output is never ``/``, the current folder or one of its parents, the home."""
    path = out.path
    cwd = Path.cwd().resolve()
    if target == Path(target.anchor):
        raise OutputError(path, f"is the root folder; {out.flag} needs a folder of its own")
    if _inside(cwd, target):
        where = "the current folder or one of its parents"
        raise OutputError(path, f"is {where}; {out.flag} needs a folder of its own")
    with contextlib.suppress(RuntimeError, OSError):
        if target == Path.home().resolve():
            raise OutputError(path, f"is your home folder; {out.flag} needs a folder of its own")


def _check_folder(out: Output, target: Path) -> None:
    """A folder output: not a file, replaced only when flightlog wrote it."""
    path = out.path
    if target.exists() and not target.is_dir():
        raise OutputError(path, f"is a file; {out.flag} writes a folder and never replaces a file")
    if target.is_dir() and any(target.iterdir()):
        if not flightlog_made(target):
            raise OutputError(
                path,
                "holds files flightlog did not write; name a new or empty folder "
                "(--force replaces only folders flightlog wrote)",
            )
        if not out.force:
            raise OutputError(path, "exists (use --force to replace it)")


def _check_file(out: Output, p: Path, target: Path) -> None:
    """A file output (or a sidecar): right suffix, not a folder, replaced only with force."""
    if p == out.path and out.suffixes and p.suffix.lower() not in out.suffixes:
        names = " or ".join(s or "a name without extension" for s in out.suffixes)
        raise OutputError(p, f"{out.flag} expects {names}, not {p.suffix or 'no extension'!r}")
    if target.is_dir():
        raise OutputError(p, f"is a folder; {out.flag} writes a file")
    if target.exists() and not target.is_file():
        raise OutputError(p, f"is {_kind(target.stat().st_mode)}; {out.flag} writes a file")
    if target.exists() and not out.force:
        raise OutputError(p, "exists (use --force to replace it)")


def _check_parent(path: Path) -> None:
    """The nearest existing ancestor must be a writable folder."""
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        if parent.is_symlink():  # dangling
            break
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(path, f"{parent} is not a folder")
    if not os.access(parent, os.W_OK | os.X_OK):
        reason = "read-only file system" if _read_only_fs(parent) else "permission denied"
        raise OutputError(path, f"cannot write in {parent}: {reason}")


def _read_only_fs(folder: Path) -> bool:
    try:
        return bool(os.statvfs(folder).f_flag & os.ST_RDONLY)
    except (OSError, AttributeError):
        return False


def _same_file(a: Path, b: Path) -> bool:
    """True when ``a`` and ``b`` are one file (a hard link too)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_outputs(outputs: Sequence[Output], inputs: Sequence[Path]) -> None:
    """Refuse, before any work, an output that would destroy something (module docstring)."""
    ins = [(i, _resolved(i)) for i in inputs]
    seen: dict[Path, str] = {}
    for out in outputs:
        for p in (out.path, *out.sidecars):
            target = _resolved(p)
            if target in seen:
                raise OutputError(p, f"{out.flag} names the same path as {seen[target]}")
            seen[target] = out.flag
            if out.folder and p == out.path:
                _check_special(out, target)
            for given, r in ins:
                if target == r or (r.is_dir() and _inside(target, r)) or _same_file(target, r):
                    raise OutputError(p, f"refusing to write over the input {given}")
                if out.folder and p == out.path and _inside(r, target):
                    raise OutputError(p, f"holds the input {given}; {out.flag} would replace it")
            if out.folder and p == out.path:
                _check_folder(out, target)
            else:
                _check_file(out, p, target)
            _check_parent(p)
    for out in outputs:  # every check passed: claim them (a second writer is refused)
        claim(out.path, out.flag)


def ensure_not_input(out: Path, inputs: list[Path]) -> None:
    """Refuse ``out`` when it is (or lies inside) one of ``inputs``."""
    o = _resolved(out)
    for i in inputs:
        r = _resolved(i)
        if o == r or (r.is_dir() and r in o.parents):
            raise OutputError(out, f"refusing to write over the input {i}")


# ----------------------------------------------------------------------------- writing


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _publish_mode(path: Path, directory: bool) -> None:
    """Give a temporary file/dir the permissions a plain ``open``/``mkdir`` would have."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_umask())


def remove_stale_temps(path: Path) -> list[Path]:
    """Remove what killed runs left of ``path``: our temporaries whose process is gone.

    Only names ``.NAME.flightlog-PID-XXXX.tmp`` beside ``path`` qualify, and a
    folder only with :data:`MARKER` inside.  Returns what was removed.
    """
    removed: list[Path] = []
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = _TEMP.match(entry.name)
        if m is None or m["name"] != path.name or alive(int(m["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_dir() and not entry.is_symlink():
                if (entry / MARKER).is_file():
                    shutil.rmtree(entry)
                    removed.append(entry)
            elif entry.is_file():
                entry.unlink()
                removed.append(entry)
    return removed


def _new_temp(path: Path, folder: bool) -> Path:
    """A new temporary file or folder beside ``path``, after clearing stale ones."""
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(path)
    prefix = f".{path.name}.flightlog-{os.getpid()}-"
    if folder:
        return Path(tempfile.mkdtemp(prefix=prefix, suffix=".tmp", dir=path.parent))
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=".tmp", dir=path.parent)
    os.close(fd)
    return Path(tmp)


@contextlib.contextmanager
def _as_output_errors(path: Path) -> Iterator[None]:
    """OS and library I/O errors inside the block as one :class:`OutputError` naming ``path``."""
    try:
        yield
    except OutputError:
        raise
    except OSError as err:
        name = Path(str(err.filename or path))
        where = "" if _TEMP.match(name.name) or name.parent == path.parent else f" ({name})"
        raise OutputError(path, f"{_reason(err)}{where}") from err
    except sqlite3.Error as err:
        raise OutputError(path, str(err)) from err
    except Exception as err:
        if type(err).__module__.split(".")[0] == "apsw":  # rosbags' sqlite driver
            raise OutputError(path, str(err) or type(err).__name__) from err
        raise


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success."""
    with _as_output_errors(path):
        tmp_path = _new_temp(path, folder=False)
        try:
            yield tmp_path
            _publish_mode(tmp_path, directory=False)
            os.replace(tmp_path, path)
        except BaseException:
            with contextlib.suppress(OSError):
                tmp_path.unlink()
            raise
        finally:
            release(path)


@contextlib.contextmanager
def staging_dir(path: Path) -> Iterator[Path]:
    """A marked temporary folder beside ``path``, removed afterwards whatever happens."""
    with _as_output_errors(path):
        tmp = _new_temp(path, folder=True)
        try:
            (tmp / MARKER).write_text(MARKER_TEXT)
            yield tmp
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def replace_folder(new: Path, path: Path) -> None:
    """Move the finished folder ``new`` onto ``path``, first removing a flightlog-made one."""
    if path.exists():
        if path.is_dir() and not flightlog_made(path) and any(path.iterdir()):
            raise OutputError(path, "holds files flightlog did not write; not replaced")
        if not path.is_dir():
            raise OutputError(path, "is a file; a folder never replaces a file")
        old = new.parent / f"{new.name}.replaced"
        path.rename(old)
        shutil.rmtree(old, ignore_errors=True)
    os.replace(new, path)


@contextlib.contextmanager
def atomic_dir(path: Path, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``path`` (marked); move it onto ``path`` on success.

    An existing folder is replaced only with ``force`` and only when flightlog
    wrote it; an empty one is filled; a file is never replaced.
    """
    check_outputs([Output(path, "the output folder", folder=True, force=force)], [])
    try:
        with staging_dir(path) as stage, _as_output_errors(path):
            inner = stage / path.name
            inner.mkdir()
            (inner / MARKER).write_text(MARKER_TEXT)
            yield inner
            _publish_mode(inner, directory=True)
            if not force and path.is_dir() and any(path.iterdir()):
                raise OutputError(path, "was written by another run meanwhile; not replaced")
            replace_folder(inner, path)
    finally:
        release(path)
