"""Per-topic accumulation of decoded rows into preallocated numpy arrays.

Importers stream messages into one :class:`TopicSink` per candidate topic; a
sink keeps its rows in growing float64 blocks (exactly preallocated when the
message count is known from an index, and bounded by the file's size:
:func:`flightlog.importers.limits.capacity_hint`), never a list of message objects, so an
import's memory is the output arrays plus one decode batch.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from flightlog.importers.limits import NS_MAX
from flightlog.importers.ros.decode import (
    KIND_COLUMNS,
    NO_STAMP,
    JoyMapping,
    array_labels,
    extractor,
    header_ns,
)
from flightlog.importers.ros.fixedblock import Batcher, FastDecode

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]


class Accumulator:
    """Rows of ``width`` float64 values with their log time and header stamp [ns].

    Stored column by column (one contiguous array per field), so a finished
    column can become a DataFrame column without a copy.  A column whose values
    have all been the same (bit for bit) is kept as that one value until one
    differs: an IMU without orientation has five (its quaternion and the flag
    saying it has none), 40 of its 104 bytes per message while reading
    (``benchmarks/bench_import.py``, peak memory); :meth:`arrays` gives it as an
    array (zeros without touching memory when the value is +0.0).
    """

    def __init__(self, width: int, capacity: int = 1024) -> None:
        self.width = width
        self.n = 0
        cap = max(int(capacity), 16)
        self.log_ns = np.empty(cap, np.int64)
        self.stamp_ns = np.empty(cap, np.int64)
        self.columns: list[F64 | None] = [None] * width  # None: constant so far
        self._value = np.zeros(width)  # the value of each constant column (once n > 0)

    def reserve(self, total: int) -> None:
        """Make room for ``total`` rows in all (one allocation instead of doublings)."""
        if total > len(self.log_ns):
            self.log_ns = np.resize(self.log_ns, total)
            self.stamp_ns = np.resize(self.stamp_ns, total)
            self.columns = [None if c is None else np.resize(c, total) for c in self.columns]

    def _room(self, k: int) -> None:
        if self.n + k > len(self.log_ns):
            self.reserve(max(2 * len(self.log_ns), self.n + k))

    def _store(self, i: int, values: F64) -> None:
        """Write ``values`` (float64) at rows ``n ...`` of column ``i``."""
        n, k = self.n, len(values)
        col = self.columns[i]
        if col is None:
            if n == 0:
                self._value[i] = values[0]
            same = values.view(np.int64) == self._value[i : i + 1].view(np.int64)
            if same.all():
                return
            col = self.columns[i] = np.empty(len(self.log_ns), np.float64)
            col[:n] = self._value[i]
        col[n : n + k] = values

    def append(self, log_ns: int, stamp_ns: int, row: Sequence[float]) -> None:
        """Add one row."""
        self._room(1)
        n = self.n
        self.log_ns[n] = log_ns
        self.stamp_ns[n] = stamp_ns
        values = np.asarray(row, np.float64)
        if len(values) != self.width:
            raise ValueError(f"a row of {len(values)} values, not {self.width}")
        for i in range(self.width):
            self._store(i, values[i : i + 1])
        self.n += 1

    def extend(self, log_ns: I64, stamp_ns: I64, rows: F64) -> None:
        """Add a block of rows (shapes (k,), (k,), (k, width))."""
        k, n = len(log_ns), self.n
        if k == 0:
            return
        self._room(k)
        self.log_ns[n : n + k] = log_ns
        self.stamp_ns[n : n + k] = stamp_ns
        for i in range(self.width):
            self._store(i, np.asarray(rows[:, i], np.float64))
        self.n += k

    def _column(self, i: int) -> F64:
        col = self.columns[i]
        if col is not None:
            return col
        value = self._value[i : i + 1]
        if value.view(np.int64)[0] == 0:  # +0.0: fresh zero pages, not resident until written
            return np.zeros(self.n)
        return np.full(self.n, value[0])

    def arrays(self) -> tuple[I64, I64, list[F64]]:
        """``(log_ns, stamp_ns, columns)`` of the rows added so far.

        Trimmed copies when more than a quarter of the capacity is unused (so the
        spare room is not kept alive by the result), views otherwise.
        """
        n = self.n
        if len(self.log_ns) > n + n // 4:
            self.log_ns, self.stamp_ns = self.log_ns[:n].copy(), self.stamp_ns[:n].copy()
            self.columns = [None if c is None else c[:n].copy() for c in self.columns]
        return self.log_ns[:n], self.stamp_ns[:n], [self._column(i)[:n] for i in range(self.width)]


class TopicSink:
    """Everything read from one topic, as rows of its kind's columns.

    Parameters
    ----------
    topic, msgtype : the source topic and its (any-spelling) message type.
    kind : see :mod:`flightlog.importers.ros.decode`.
    joy : axis mapping for ``sensor_msgs/Joy``.
    expected : message count from the file's index, if known (preallocation).
    """

    def __init__(
        self, topic: str, msgtype: str, kind: str, joy: JoyMapping, expected: int | None = None
    ) -> None:
        self.topic = topic
        self.msgtype = msgtype
        self.kind = kind
        self.columns: tuple[str, ...] = KIND_COLUMNS[kind]
        self._extract = extractor(kind, joy)
        self._expected = expected
        self.acc: Accumulator | None = None
        if self.columns:
            self.acc = Accumulator(len(self.columns), capacity=expected or 1024)
        self.batcher: Batcher | None = None
        self.failed = 0
        self.first_error = ""
        self.mismatched = 0
        self._released = 0
        self.frame_id: str | None = None
        """``header.frame_id`` of the first message (the sensor frame of an IMU)."""
        self.notes: list[str] = []
        """Why the topic could not feed a role it was a candidate for."""
        self.span_ns: tuple[int, int] | None = None
        """First and last log time [ns] of the decoded rows (kept by :meth:`release`)."""

    @property
    def count(self) -> int:
        """Rows decoded so far."""
        return self._released if self.acc is None else self.acc.n

    def release(self) -> None:
        """Drop the decoded values once the role frames hold copies (keeps :attr:`count`)."""
        if self.acc is not None:
            self._released = self.acc.n
            if self.acc.n:
                t = self.acc.log_ns[: self.acc.n]
                self.span_ns = (int(t.min()), int(t.max()))
            self.acc = None
            self.batcher = None  # it holds the accumulator too

    def row(self, msg: Any) -> tuple[int, tuple[float, ...]]:
        """``(stamp_ns, row)`` of one decoded message."""
        return header_ns(msg), self._extract(msg)

    def add(self, log_ns: int, msg: Any) -> None:
        """Add one decoded message received at ``log_ns``."""
        try:
            stamp, row = self.row(msg)
        except Exception as err:
            self.fail(err)
            return
        if self.frame_id is None:
            self.frame_id = frame_of(msg)
        if self.acc is None:  # array kind: columns from the first message
            self.columns = array_labels(msg)
            self.acc = Accumulator(len(self.columns), capacity=self._expected or 1024)
        if len(row) != self.acc.width:
            self.mismatched += 1
            return
        if not NO_STAMP <= stamp <= NS_MAX:
            self.fail(ValueError(f"header stamp {stamp} ns is past the int64 range"))
            return
        self.acc.append(log_ns, stamp, row)

    def fail(self, err: BaseException) -> None:
        """Count a message that could not be decoded."""
        self.failed += 1
        if not self.first_error:
            self.first_error = f"{type(err).__name__}: {err}"

    def use_fast(self, fast: FastDecode, decode: Callable[[bytes], Any]) -> Batcher:
        """Switch this sink to batched raw decoding; ``decode`` is the generic fallback."""
        acc = self.acc
        assert acc is not None and self.kind == fast.block.kind

        def fallback(payload: bytes) -> tuple[int, tuple[float, ...]] | None:
            try:
                return self.row(decode(payload))
            except Exception as err:
                self.fail(err)
                return None

        self.batcher = Batcher(fast, acc.extend, fallback)
        return self.batcher

    def finish(self) -> None:
        """Decode whatever is still batched."""
        if self.batcher is not None:
            self.batcher.flush()

    def problems(self) -> list[str]:
        """Warnings about messages that were skipped (and why the topic was unusable)."""
        out = list(self.notes)
        if self.failed:
            out.append(
                f"{self.topic}: {self.failed} message(s) could not be decoded and were skipped "
                f"(first: {self.first_error})"
            )
        if self.mismatched:
            out.append(
                f"{self.topic}: {self.mismatched} message(s) with a different number of values "
                f"than the first ({len(self.columns)}) were skipped"
            )
        return out


def frame_of(msg: Any) -> str:
    """``header.frame_id`` of a decoded message ("" without one)."""
    header = getattr(msg, "header", None)
    return str(getattr(header, "frame_id", "") or "")


def raw_handler(
    sink: TopicSink, decode: Callable[[bytes], Any], fast: FastDecode | None
) -> Callable[[int, bytes], None]:
    """``handler(log_ns, payload)`` feeding ``sink``: batched fixed-block decoding when
    ``fast`` is given (a standard Imu or QuaternionStamped channel), else ``decode`` then
    extraction.
    """
    if fast is not None:
        batcher = sink.use_fast(fast, decode)
        if sink.kind == "imu":  # the sensor frame, for its mounting: once, not per message

            def first(data: bytes) -> None:
                try:
                    sink.frame_id = frame_of(decode(data))
                except Exception:
                    sink.frame_id = ""

            batcher.on_first = first
        return batcher  # callable per message, and ``add_block`` for the MCAP scan's runs

    def handle(log_ns: int, data: bytes) -> None:
        try:
            msg = decode(data)
        except Exception as err:
            sink.fail(err)
            return
        sink.add(log_ns, msg)

    return handle
