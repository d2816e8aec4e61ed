"""Binary DataFlash (``.bin``): records found by a vectorised walk, decoded per type with numpy.

See :mod:`flightlog.importers.ardupilot.dataflash` for the format and why this
is hand-written: one pass of :func:`chain` finds the records with
``DFReader_binary``'s resynchronisation rules, then each wanted type is cut out
of the file with a strided view (:func:`gather`) and read as a structured dtype.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.errors import LogFormatError
from flightlog.importers.ardupilot.dataflash import (
    _SIZES,
    FMT_FORMAT,
    FMT_LENGTH,
    FMT_TYPE,
    FORMAT_CHARS,
    HEAD1,
    HEAD2,
    I64,
    STRING_CHARS,
    Columns,
    DataFlash,
    MessageFormat,
    null_term,
)


def _struct_ok(fmt: str, length: int) -> bool:
    """Whether records of this format can be unpacked (pymavlink skips those that cannot)."""
    return (
        all(c in FORMAT_CHARS for c in fmt) and sum(int(_SIZES[ord(c)]) for c in fmt) == length - 3
    )


def gather(buf: npt.NDArray[np.uint8], offs: I64, width: int) -> npt.NDArray[np.uint8]:
    """Bytes ``[off, off + width)`` for each offset, one row each (a strided window, no index)."""
    if width <= 0 or len(buf) < width:
        return np.zeros((len(offs), max(width, 0)), np.uint8)
    win = np.lib.stride_tricks.as_strided(buf, (len(buf) - width + 1, width), (1, 1))
    rows: npt.NDArray[np.uint8] = win[offs]
    return rows


END_GARBAGE = 528
"""Bytes at the end of a log in which pymavlink takes a record it cannot unpack for garbage."""


def chain(cand: I64, length: I64, n: int) -> tuple[npt.NDArray[np.bool_], int]:
    """Which header candidates a sequential reader visits, and where it stops.

    ``cand`` are the sorted positions of ``A3 95 <defined type>``, ``length`` their
    record lengths (-2: a type whose records cannot be unpacked; pymavlink steps
    over its 3 header bytes).  From each candidate the reader goes to the first
    candidate at or after the end of its record (skipping bytes in between, as
    pymavlink resynchronises); a record cut by the end of the file stops it.  The
    path from the first candidate is found by pointer doubling: after ``k`` rounds
    every candidate within ``2**k`` steps is marked, so about ``log2(records)``
    vectorised rounds replace a byte-by-byte Python loop.  Returns the visited
    mask and the position where reading stopped (``n`` at a clean end).
    """
    m = len(cand)
    if m == 0:
        return np.zeros(0, dtype=bool), n
    step = np.where(length > 0, length, 3)
    # a record cut by the end of the file stops the reader, and so does one it cannot
    # unpack within the last 528 bytes (pymavlink takes those for end-of-log garbage)
    cut = ((length > 0) & (cand + length > n)) | ((length < 0) & (n - cand - 3 < END_GARBAGE))
    succ = np.searchsorted(cand, cand + step, side="left").astype(np.int64)
    succ[cut] = m
    jump = np.append(succ, m)
    on = np.zeros(m + 1, dtype=bool)
    on[0] = True
    while jump[0] != m:
        on[jump[np.flatnonzero(on)]] = True
        jump = jump[jump]
    on[jump[np.flatnonzero(on)]] = True
    visited = on[:m]
    stops = np.flatnonzero(visited & cut)
    return visited & ~cut, int(cand[stops[0]]) if len(stops) else n


class BinaryDataFlash(DataFlash):
    """A binary ``.bin`` log (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:  # mapped, not read: the OS pages in what the decoding touches
            self._buf: npt.NDArray[np.uint8] = np.memmap(path, dtype=np.uint8, mode="r")
        except (OSError, ValueError) as err:
            why = err.strerror if isinstance(err, OSError) and err.strerror else err
            raise LogFormatError(path, f"cannot read: {why}") from err
        if len(self._buf) < 3 or self._buf[0] != HEAD1 or self._buf[1] != HEAD2:
            raise LogFormatError(path, "not a DataFlash log (no A3 95 record header at the start)")
        self._index()
        self._read_units()

    def _headers(self) -> tuple[I64, npt.NDArray[np.uint8]]:
        """Positions and type bytes of every ``A3 95`` pair with a type byte after it."""
        buf, n, step = self._buf, len(self._buf), 1 << 26
        parts = []
        for lo in range(0, n - 2, step):  # in blocks: no file-sized temporary
            hi = min(lo + step, n - 2)
            pos = np.flatnonzero(buf[lo:hi] == HEAD1).astype(np.int64) + lo
            parts.append(pos[buf[pos + 1] == HEAD2])
        heads = np.concatenate(parts) if parts else np.zeros(0, np.int64)
        return heads, np.asarray(buf[heads + 2])

    def _definitions(self, fmt_offs: I64) -> dict[int, MessageFormat]:
        """The formats FMT records at ``fmt_offs`` define (a type's last definition wins)."""
        defined: dict[int, MessageFormat] = {FMT_TYPE: FMT_FORMAT}
        fmt_offs = fmt_offs[fmt_offs + FMT_LENGTH <= len(self._buf)]
        rows = gather(self._buf, fmt_offs + 3, FMT_LENGTH - 3).view(FMT_FORMAT.dtype())
        for ftype, flen, name, fchars, fcols in rows.reshape(-1).tolist():
            length, chars, cols = int(flen), null_term(fchars), null_term(fcols)
            defined[int(ftype)] = MessageFormat(
                int(ftype),
                null_term(name),
                length if _struct_ok(chars, length) else -2,
                chars,
                tuple(cols.split(",")) if cols else (),
            )
        return defined

    def _index(self) -> None:
        """Find the records (:func:`chain`) and group them by type."""
        n = len(self._buf)
        heads, kinds = self._headers()
        fmt_offs = heads[kinds == FMT_TYPE]
        while True:
            defined = self._definitions(fmt_offs)
            lengths = np.full(256, -1, dtype=np.int64)
            for t, f in defined.items():
                lengths[t] = f.length
            known = lengths[kinds] != -1
            cand, length = heads[known], lengths[kinds[known]]
            visited, stop = chain(cand, length, n)
            on_chain = cand[visited & (self._buf[cand + 2] == FMT_TYPE)]
            if len(on_chain) == len(fmt_offs):
                break
            fmt_offs = on_chain  # a false FMT inside some payload: define from real ones only
        offs = cand[visited & (length > 0)]
        types = self._buf[offs + 2]
        used = int(lengths[types].sum())
        skipped = (stop if stop < n else n) - used
        if skipped > 0:
            self.warnings.append(
                f"{skipped} byte(s) that are no record of a defined type were skipped"
            )
        if stop < n and lengths[self._buf[stop + 2]] < 0:
            self.warnings.append(
                f"a record that cannot be unpacked at byte {stop}, {n - stop} bytes before the "
                "end, ends the log (as in pymavlink: end-of-log garbage); the rest is not read"
            )
        elif stop < n:
            self.warnings.append(
                f"the file ends inside a record ({n - stop} bytes): it looks truncated; "
                "that last record is lost"
            )
        self._offs, self._types = offs, types
        order = np.argsort(types, kind="stable")
        per_type = np.bincount(types, minlength=256)
        bounds = np.concatenate([[0], np.cumsum(per_type)])
        for t, fmt in defined.items():
            if fmt.length < 0:
                fmt = MessageFormat(t, fmt.name, 0, fmt.format, fmt.columns)
            self.formats[fmt.name] = fmt
            if per_type[t]:
                self.counts[fmt.name] = int(per_type[t])
                self._seq[fmt.name] = order[bounds[t] : bounds[t + 1]].astype(np.int64)

    def _raw(self, fmt: MessageFormat) -> npt.NDArray[Any]:
        rows = gather(self._buf, self._offs[self.sequence(fmt.name)] + 3, fmt.length - 3)
        return rows.view(fmt.dtype()).reshape(-1)

    def _decode(self, name: str) -> Columns:
        fmt = self.formats[name]
        rec = self._raw(fmt)
        out: Columns = {}
        for i, (col, c) in enumerate(zip(fmt.columns, fmt.format, strict=False)):
            raw = rec[f"f{i}"]
            if c in STRING_CHARS:
                out[col] = np.array([null_term(bytes(v)) for v in raw], dtype=object)
                continue
            mult = FORMAT_CHARS[c][1]
            if mult is None:
                out[col] = np.ascontiguousarray(raw)
            else:  # pymavlink divides by 1/mult ("more accurate"): the same bits here
                out[col] = raw.astype(np.float64) / (1.0 / mult)
        return out

    def _record_times(self, seq: I64) -> I64:
        out = np.zeros(len(seq), np.int64)
        types = self._types[seq]
        by_id = {f.type_id: f for f in self.formats.values()}
        for t in np.unique(types):
            fmt = by_id[int(t)]
            clock = self.clock_column(fmt.name)
            if clock is None:
                continue
            sel = types == t
            i = fmt.columns.index(clock)
            skip = 3 + sum(int(_SIZES[ord(c)]) for c in fmt.format[:i])
            dt = FORMAT_CHARS[fmt.format[i]][0]
            raw = gather(self._buf, self._offs[seq[sel]] + skip, np.dtype(dt).itemsize)
            vals = raw.view(dt).reshape(-1).astype(np.int64)
            out[sel] = vals if clock == "TimeUS" else vals * 1000
        return out
