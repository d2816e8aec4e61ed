"""Text DataFlash (``.log``): one ``NAME, v1, v2, ...`` line per record, values already scaled."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.errors import LogFormatError
from flightlog.importers.ardupilot.dataflash import (
    FMT_FORMAT,
    FORMAT_CHARS,
    I64,
    STRING_CHARS,
    Columns,
    DataFlash,
    MessageFormat,
)


class TextDataFlash(DataFlash):
    """A text ``.log`` (one ``NAME, v1, v2, ...`` line per record, values already scaled).

    The lines are read as pymavlink's ``DFReader_text`` reads them: the delimiter
    is ``", "`` (``","`` if the first FMT line has no space); lines of an unknown
    type or with too few fields are skipped.  A text field that holds the
    delimiter keeps the rest of the line (pymavlink cuts it there).
    """

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:
            text = path.read_bytes().decode("utf-8", errors="replace")
        except OSError as err:
            raise LogFormatError(path, f"cannot read: {err.strerror or err}") from err
        start = text.find("FMT, ")
        self._delim = ", "
        if start < 0:
            start = text.find("FMT,")
            self._delim = ","
        if start < 0:
            raise LogFormatError(path, "not a DataFlash text log (no FMT line)")
        self._rows: dict[str, list[list[str]]] = {}
        self.formats["FMT"] = FMT_FORMAT
        self._parse(text[start:].splitlines())
        self._read_units()

    def _parse(self, lines: list[str]) -> None:
        d = self._delim
        seq: dict[str, list[int]] = {}
        for i, line in enumerate(lines):
            parts = line.rstrip().split(d)
            if len(parts) < 2:
                continue
            name = parts[0]
            if len(parts) == 5 and parts[-1] == ",":  # an empty format and columns, as pymavlink
                parts = [*parts[:-1], "", ""]
            if name == "FMT":
                self._define(parts[1:])
            fmt = self.formats.get(name)
            if fmt is None or len(parts) < len(fmt.format) + 1:
                continue
            vals = parts[1:]
            if len(vals) > len(fmt.format) and fmt.format and fmt.format[-1] in STRING_CHARS:
                vals = [*vals[: len(fmt.format) - 1], d.join(vals[len(fmt.format) - 1 :])]
            self._rows.setdefault(name, []).append(vals)
            seq.setdefault(name, []).append(i)
        for name, rows in self._rows.items():
            self.counts[name] = len(rows)
            self._seq[name] = np.asarray(seq[name], dtype=np.int64)
        self._n_lines = len(lines)

    def _define(self, f: list[str]) -> None:
        if len(f) < 4:
            return
        if self._delim == ",":
            f = [*f[:4], ",".join(f[4:])]
        try:
            ftype, length = int(f[0]), int(f[1])
        except ValueError:
            return
        name, chars = f[2].strip(), f[3].strip()
        cols = f[4].strip() if len(f) > 4 else ""
        if name == "FMT" and cols == "Type,Length,Name,Format":
            cols = "Type,Length,Name,Format,Columns"
        if all(c in FORMAT_CHARS for c in chars):
            self.formats[name] = MessageFormat(
                ftype, name, length, chars, tuple(cols.split(",")) if cols else ()
            )

    def _decode(self, name: str) -> Columns:
        fmt = self.formats[name]
        rows = self._rows.get(name, [])
        out: Columns = {}
        for j, (col, c) in enumerate(zip(fmt.columns, fmt.format, strict=False)):
            vals = [r[j].strip() for r in rows]
            if c in STRING_CHARS:
                out[col] = np.array(vals, dtype=object)
            elif c == "a":
                out[col] = np.array([v for v in vals], dtype=object)
            else:
                out[col] = _numbers(vals, c)
        return out

    def _record_times(self, seq: I64) -> I64:
        if not hasattr(self, "_all_times"):
            t = np.zeros(self._n_lines, np.int64)
            for name in self.timed_types():
                t[self._seq[name]] = self.time_us(name)
            self._all_times = t
        out: I64 = self._all_times[seq]
        return out


def _numbers(vals: list[str], c: str) -> npt.NDArray[Any]:
    """Text values of format char ``c`` as numbers: integers stay integers, 'nan' allowed."""
    integer = FORMAT_CHARS[c][1] is None and c not in "fdg"
    conv: Callable[[str], Any] = int if integer else float
    try:
        return np.array([conv(v) for v in vals], dtype=np.int64 if integer else np.float64)
    except (ValueError, OverflowError):
        out = np.empty(len(vals), np.float64)
        for i, v in enumerate(vals):
            try:
                out[i] = float(v)
            except ValueError:
                out[i] = math.nan
        return out
