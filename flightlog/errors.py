"""Errors of the I/O layer; the roots are shared with the numerics packages."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from controller.errors import (
    FlightlogError,
    FlightlogWarning,
    InputError,
    ParameterError,
    plain_text,
)

__all__ = [
    "FlightlogError",
    "FlightlogWarning",
    "InputError",
    "InputFileError",
    "LogFormatError",
    "MissingStreamError",
    "OutputError",
    "ParameterError",
    "naming_log",
    "one_line",
    "show_path",
]

_MARK = re.compile(r'^in "[^"]*", line (\d+), column (\d+):?$')


def show_path(path: str | Path) -> str:
    """A path as it goes into a message: as is, or quoted with escapes when it holds a
    newline or another character that would not print (so the message stays one line)."""
    text = str(path)
    return text if text.isprintable() else repr(text)


def one_line(text: str) -> str:
    """A (library's) multi-line message as one line: lines joined with ``; ``, source
    snippets and their ``^`` caret lines dropped, a YAML ``in "...", line L, column C``
    mark folded into the line before; numpy scalar reprs as plain values."""
    lines = [ln.strip() for ln in plain_text(text).splitlines()]
    out: list[str] = []
    for i, ln in enumerate(lines):
        caret_below = i + 1 < len(lines) and lines[i + 1].startswith("^")
        if not ln or ln.startswith("^") or caret_below:
            continue
        mark = _MARK.match(ln)
        if mark and out:
            out[-1] += f" (line {mark[1]}, column {mark[2]})"
        else:
            out.append(ln)
    return "; ".join(out)


class LogFormatError(FlightlogError):
    """A file could not be read as a flight log (unknown, damaged or unsupported)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = one_line(reason)
        super().__init__(f"{show_path(path)}: {self.reason}")


class MissingStreamError(FlightlogError):
    """A stream (role) the caller needs is not in the log, or a named topic is absent."""

    def __init__(self, path: str | Path, role: str, reason: str) -> None:
        self.path = str(path)
        self.role = role
        self.reason = one_line(reason)
        super().__init__(f"{show_path(path)}: {role}: {self.reason}")


class OutputError(FlightlogError):
    """An output path is unusable (would overwrite an input, non-empty directory, ...)."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = str(path)
        self.reason = one_line(reason)
        super().__init__(f"{show_path(path)}: {self.reason}")


class InputFileError(FlightlogError):
    """An input file cannot be read: missing, not a regular file, unreadable, not UTF-8, ..."""

    def __init__(self, path: str | Path, what: str, reason: str) -> None:
        self.path = str(path)
        self.what = what
        self.reason = one_line(reason)
        super().__init__(f"{show_path(path)} ({what}): {self.reason}")


@contextmanager
def naming_log(source: str | Path, doing: str) -> Iterator[None]:
    """An :class:`InputError` of the numerics (a repeated time, a non-finite sample, no
    launch to seed from) raised while a log's samples are used becomes a
    :class:`LogFormatError` naming the log: the controller knows samples, not files, and a
    user with a batch of logs must be told which one."""
    try:
        yield
    except InputError as err:
        raise LogFormatError(source or "the log", f"{doing}: {err}") from err
