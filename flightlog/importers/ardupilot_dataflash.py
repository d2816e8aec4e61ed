"""ArduPilot DataFlash logs, binary (``.bin``) and text (``.log``): records -> typed columns.

This is the format reader; :mod:`flightlog.importers.ardupilot` turns its
columns into canonical streams.

A binary log is a sequence of records ``A3 95 <type> <payload>``.  ``FMT``
records (type 128) give each type's name, length, field format characters
and column names; ``FMTU`` records give per-column unit and multiplier ids,
resolved through ``UNIT`` and ``MULT`` records, and mark the instance column
(``#``).  The format characters and their multipliers are those of
pymavlink's ``DFReader`` (``c``/``C``/``e``/``E`` hundredths, ``L`` 1e-7
degrees), so :meth:`DataFlash.columns` gives exactly the values pymavlink's
``DFMessage`` attributes give.

Why this is hand-written and not a loop over pymavlink's ``recv_msg()``:
pymavlink builds one Python object per record (about 15-20 us each here), so
a 3 MB log takes seconds.  Here one compiled pass finds the records
(:func:`chain`, vectorised, with the resynchronisation rules of
``DFReader_binary``: skip a byte until a header of a defined type, stop at a
record cut by the end of the file), and each *wanted* type is then decoded at
once with a numpy structured dtype; ``benchmarks/bench_dataflash.py`` prints the ratio.
pymavlink stays the reference: the tests compare counts, times and values
with it on every real log.

Clock: ``TimeUS`` (microseconds since boot), or ``TimeMS`` in old logs (and
``T`` for their GPS records, whose ``TimeMS`` is GPS time of week).  A record
without a clock field (``PARM``, ``MSG`` of old logs) takes the time of the
last timed record before it in the file, like pymavlink (the first timed
record's if none came before).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.errors import LogFormatError

HEAD1, HEAD2, FMT_TYPE, FMT_LENGTH = 0xA3, 0x95, 0x80, 89
I64 = npt.NDArray[np.int64]
Columns = dict[str, npt.NDArray[Any]]

# format char -> (numpy dtype, multiplier), as pymavlink's DFReader.FORMAT_TO_STRUCT
FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("(32,)<i2", None),
    "b": ("<i1", None),
    "B": ("<u1", None),
    "g": ("<f2", None),
    "h": ("<i2", None),
    "H": ("<u2", None),
    "i": ("<i4", None),
    "I": ("<u4", None),
    "f": ("<f4", None),
    "n": ("S4", None),
    "N": ("S16", None),
    "Z": ("S64", None),
    "c": ("<i2", 0.01),
    "C": ("<u2", 0.01),
    "e": ("<i4", 0.01),
    "E": ("<u4", 0.01),
    "L": ("<i4", 1.0e-7),
    "d": ("<f8", None),
    "M": ("<i1", None),
    "q": ("<i8", None),
    "Q": ("<u8", None),
}
STRING_CHARS = frozenset("nNZ")
_SIZES = np.full(256, -1, dtype=np.int16)
for _c, (_dt, _) in FORMAT_CHARS.items():
    _SIZES[ord(_c)] = np.dtype(_dt).itemsize


@dataclass(frozen=True)
class MessageFormat:
    """One record type as its ``FMT`` (and ``FMTU``) records define it.

    Attributes
    ----------
    type_id : the record type byte (text logs: the FMT's type field).
    name : message name (``IMU``, ``ATT``, ...).
    length : record length in bytes, header included.
    format : one format character per column.
    columns : column names.
    units : unit label per column from ``FMTU``/``UNIT`` (``""`` unknown), None without FMTU.
    mults : ``MULT`` multiplier per column (None where none applies), None without FMTU.
    instance : the instance column (``#`` in FMTU), if any.
    """

    type_id: int
    name: str
    length: int
    format: str
    columns: tuple[str, ...]
    units: tuple[str, ...] | None = None
    mults: tuple[float | None, ...] | None = None
    instance: str | None = None

    def dtype(self) -> np.dtype[Any]:
        """Packed little-endian structured dtype of the payload (after the 3 header bytes)."""
        names = list(self.columns) + [
            f"_pad{i}" for i in range(len(self.columns), len(self.format))
        ]
        return np.dtype([(n, FORMAT_CHARS[c][0]) for n, c in zip(names, self.format, strict=True)])

    def unit(self, column: str) -> str:
        """The column's unit label (``""`` when the log does not say)."""
        if self.units is None or column not in self.columns:
            return ""
        return self.units[self.columns.index(column)]

    def scale(self, column: str) -> float:
        """Multiplier from the values :meth:`DataFlash.columns` gives to ``unit(column)``.

        A format character with its own multiplier (``c``, ``L``, ...) is already
        applied (pymavlink's rule); otherwise the ``MULT`` id of the column, if any.
        """
        i = self.columns.index(column)
        if FORMAT_CHARS[self.format[i]][1] is not None or self.mults is None:
            return 1.0
        m = self.mults[i]
        return 1.0 if m is None or m == 0 else m


def null_term(raw: bytes) -> str:
    """Bytes up to the first NUL as text (UTF-8, else Latin-1), as pymavlink does."""
    raw = raw.split(b"\0", 1)[0]
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("ISO-8859-1")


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
    cut = (length > 0) & (cand + length > n)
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


class DataFlash:
    """A DataFlash log's record types, counts, columns and clock (binary or text).

    Attributes
    ----------
    path : the file.
    formats : message name -> :class:`MessageFormat`, for every type the log defines.
    counts : message name -> number of records (as pymavlink's ``recv_msg`` loop counts).
    warnings : what was skipped or cut.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.formats: dict[str, MessageFormat] = {}
        self.counts: dict[str, int] = {}
        self.warnings: list[str] = []
        self._seq: dict[str, I64] = {}
        self._cache: dict[str, Columns] = {}
        self._time_cache: dict[str, I64] = {}

    # -- subclass interface -------------------------------------------------
    def _decode(self, name: str) -> Columns:
        raise NotImplementedError

    def _record_times(self, seq: I64) -> I64:
        """Clock [us] of the records with file sequence numbers ``seq`` (all timed)."""
        raise NotImplementedError

    # -- public ---------------------------------------------------------------
    def __contains__(self, name: str) -> bool:
        return self.counts.get(name, 0) > 0

    def columns(self, name: str) -> Columns:
        """Every column of message ``name``: numbers (pymavlink's multipliers applied), text."""
        if name not in self._cache:
            self._cache[name] = self._decode(name) if name in self else {}
        return self._cache[name]

    def column(self, name: str, column: str) -> npt.NDArray[np.float64]:
        """One numeric column as float64 in the log's own unit (see :meth:`MessageFormat.scale`)."""
        fmt = self.formats[name]
        v = np.asarray(self.columns(name)[column], dtype=np.float64)
        s = fmt.scale(column)
        return v if s == 1.0 else v * s

    def clock_column(self, name: str) -> str | None:
        """The column that holds ``name``'s boot time (``TimeUS``, ``TimeMS``, GPS ``T``)."""
        fmt = self.formats.get(name)
        if fmt is None or not fmt.columns:
            return None
        first = fmt.columns[0]
        if first == "TimeUS":
            return first
        if name.startswith("GPS") and "T" in fmt.columns and "Week" in fmt.columns:
            return "T"  # old GPS: TimeMS is GPS time of week, T is boot time [ms]
        if first == "TimeMS":
            return first
        return None

    def time_us(self, name: str) -> I64:
        """Boot time [us] of every record of ``name`` (carried from the last timed record)."""
        if name in self._time_cache:
            return self._time_cache[name]
        clock = self.clock_column(name)
        if clock is not None:
            raw = np.asarray(self.columns(name)[clock]).astype(np.int64)
            t = raw if clock == "TimeUS" else raw * 1000
        else:
            t = self._carried_time(self._seq.get(name, np.zeros(0, np.int64)))
        self._time_cache[name] = t
        return t

    def sequence(self, name: str) -> I64:
        """File position (record number) of every record of ``name``."""
        return self._seq.get(name, np.zeros(0, np.int64))

    def timed_types(self) -> list[str]:
        """Message names that carry their own clock field."""
        return [n for n in self.counts if self.counts[n] and self.clock_column(n) is not None]

    def _carried_time(self, seq: I64) -> I64:
        timed = [self._seq[n] for n in self.timed_types()]
        if not timed or not len(seq):
            return np.zeros(len(seq), np.int64)
        all_timed = np.sort(np.concatenate(timed))
        before = np.searchsorted(all_timed, seq, side="left") - 1
        src = all_timed[np.clip(before, 0, None)]  # before the first: the first timed record's
        return self._record_times(src)

    def _set_units(self, fmtu: Columns, units: dict[str, str], mults: dict[str, float]) -> None:
        """Apply FMTU rows (FmtType, UnitIds, MultIds) to the formats, last row per type wins."""
        by_id = {f.type_id: f for f in self.formats.values()}
        for ftype, uids, mids in zip(
            fmtu.get("FmtType", []), fmtu.get("UnitIds", []), fmtu.get("MultIds", []), strict=False
        ):
            fmt = by_id.get(int(ftype))
            if fmt is None:
                continue
            n = len(fmt.columns)
            unit = tuple(units.get(uids[i], "") if i < len(uids) else "" for i in range(n))
            mult = tuple(mults.get(mids[i]) if i < len(mids) else None for i in range(n))
            inst = fmt.columns[uids.index("#")] if "#" in uids[:n] else None
            new = MessageFormat(
                fmt.type_id, fmt.name, fmt.length, fmt.format, fmt.columns, unit, mult, inst
            )
            self.formats[fmt.name] = new
            by_id[fmt.type_id] = new

    def _read_units(self) -> None:
        units: dict[str, str] = {}
        mults: dict[str, float] = {}
        if "UNIT" in self:
            u = self.columns("UNIT")
            units = {
                chr(int(i) & 0xFF): str(lab) for i, lab in zip(u["Id"], u["Label"], strict=True)
            }
        if "MULT" in self:
            m = self.columns("MULT")
            # logged as doubles of float32 values: rounded to 7 digits, as pymavlink does
            mults = {
                chr(int(i) & 0xFF): float(f"{float(v):.7g}")
                for i, v in zip(m["Id"], m["Mult"], strict=True)
            }
        if "FMTU" in self:
            self._set_units(self.columns("FMTU"), units, mults)


FMT_FORMAT = MessageFormat(
    FMT_TYPE, "FMT", FMT_LENGTH, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns")
)


class BinaryDataFlash(DataFlash):
    """A binary ``.bin`` log (see the module docstring)."""

    def __init__(self, path: Path) -> None:
        super().__init__(path)
        try:
            self._buf: npt.NDArray[np.uint8] = np.fromfile(path, dtype=np.uint8)
        except OSError as err:
            raise LogFormatError(path, f"cannot read: {err.strerror or err}") from err
        if len(self._buf) < 3 or self._buf[0] != HEAD1 or self._buf[1] != HEAD2:
            raise LogFormatError(path, "not a DataFlash log (no A3 95 record header at the start)")
        self._index()
        self._read_units()

    def _headers(self) -> tuple[I64, npt.NDArray[np.uint8]]:
        """Positions and type bytes of every ``A3 95`` pair with a type byte after it."""
        buf = self._buf
        pos = np.flatnonzero(buf[:-2] == HEAD1)
        pos = pos[buf[pos + 1] == HEAD2].astype(np.int64)
        return pos, buf[pos + 2]

    def _definitions(self, fmt_offs: I64) -> dict[int, MessageFormat]:
        """The formats FMT records at ``fmt_offs`` define (a type's last definition wins)."""
        defined: dict[int, MessageFormat] = {FMT_TYPE: FMT_FORMAT}
        fmt_offs = fmt_offs[fmt_offs + FMT_LENGTH <= len(self._buf)]
        rows = gather(self._buf, fmt_offs + 3, FMT_LENGTH - 3).view(FMT_FORMAT.dtype())
        for r in rows.reshape(-1):
            length, chars = int(r["Length"]), null_term(bytes(r["Format"]))
            cols = null_term(bytes(r["Columns"]))
            defined[int(r["Type"])] = MessageFormat(
                int(r["Type"]),
                null_term(bytes(r["Name"])),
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
        if stop < n:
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
        for col, c in zip(fmt.columns, fmt.format, strict=False):
            raw = rec[col]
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


def is_binary_dataflash(path: Path) -> bool:
    """A file starting with a FMT record header ``A3 95 80``."""
    with path.open("rb") as fh:
        return fh.read(3) == bytes([HEAD1, HEAD2, FMT_TYPE])


def is_text_dataflash(path: Path) -> bool:
    """A text file whose first kilobytes hold a ``FMT, 128, 89, FMT, ...`` line."""
    with path.open("rb") as fh:
        head = fh.read(8000)
    if b"\0" in head:
        return False
    text = head.decode("utf-8", errors="replace")
    return any(line.startswith(("FMT, ", "FMT,")) and "BBnNZ" in line for line in text.splitlines())


def open_dataflash(path: Path) -> DataFlash:
    """The binary or text reader for ``path``."""
    return BinaryDataFlash(path) if is_binary_dataflash(path) else TextDataFlash(path)
