"""ArduPilot DataFlash logs, binary (``.bin``) and text (``.log``): records -> typed columns.

This is the format reader; :mod:`flightlog.importers.ardupilot.importer` turns its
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
pymavlink builds one Python object per record (about 20 us each here), so a
3 MB log takes 2 s.  Here a vectorised pass finds the records
(:func:`flightlog.importers.ardupilot.dataflash_bin.chain`, with the
resynchronisation rules of ``DFReader_binary``: skip a byte until a header of a
defined type, stop at a record cut by the end of the file), and each *wanted*
type is then decoded at once with a numpy structured dtype: 12-19 x faster on
the real logs (``benchmarks/bench_dataflash.py`` prints the ratio).  pymavlink
stays the reference: the tests compare counts, times and values with it on
every real log.  Text logs (:mod:`flightlog.importers.ardupilot.dataflash_text`)
are read line by line.

Clock: ``TimeUS`` (microseconds since boot), or ``TimeMS`` in old logs (and
``T`` for their GPS records, whose ``TimeMS`` is GPS time of week).  A record
without a clock field (``PARM``, ``MSG`` of old logs) takes the time of the
last timed record before it in the file, like pymavlink (the first timed
record's if none came before).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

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
        """Packed little-endian structured dtype of the payload, fields ``f0``, ``f1``, ...

        Positional names: a FMT may name fewer or more columns than it has format
        characters, or name one twice; column ``i`` is field ``f{i}``.
        """
        return np.dtype([(f"f{i}", FORMAT_CHARS[c][0]) for i, c in enumerate(self.format)])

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


FMT_FORMAT = MessageFormat(
    FMT_TYPE, "FMT", FMT_LENGTH, "BBnNZ", ("Type", "Length", "Name", "Format", "Columns")
)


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
