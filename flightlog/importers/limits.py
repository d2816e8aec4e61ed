"""What a file declares, held against what it can be: every importer's guard.

A damaged or hostile file can claim anything: a chunk that inflates to
gigabytes, a message count of 2**40, times past the int64 nanosecond range.
The rules, one function each, shared by every reader:

* :class:`InflateBudget`: decompress (zstd, lz4, bz2) with an output limit.
  One budget per file: it inflates to at most :data:`MAX_RATIO` times its real
  size in all; a chunk declaring more is refused before any work, and no
  output grows past its limit, however the compressed stream is built.
* :func:`capacity_hint`: a declared message count becomes a preallocation only
  up to a bound from the file's real size (more rows still fit: the arrays
  grow as they fill).
* :func:`shortfall`: what was read against every count the file declares
  (statistics, chunk indexes, a bag index, ``metadata.yaml``), said as one
  warning line with the numbers.
* :func:`in_ns_range`: a time stamp [ns] a numpy ``int64`` can hold.
* :func:`embedded_roles`: the role -> topic map a flightlog writer embeds,
  checked for shape (a damaged one is ignored with a warning, never a crash).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

MAX_RATIO = 1024
"""Most uncompressed bytes per byte of file that a reader inflates in all.

Flight logs compress 2-20 fold (every message has its own time stamps and
sensor noise); zstd's run-length blocks reach about 32000 fold, which is what a
"decompression bomb" uses.  The budget of a file is this many times its size,
at least :data:`MIN_BUDGET`: a 128 KiB file inflates to 256 MiB at most."""

MIN_BUDGET = 256 << 20
"""[B] inflated bytes always allowed per file, however small it is."""

MAX_CHUNK = 4 << 30
"""[B] largest single chunk inflated (the ``mcap`` library's own record size limit)."""

MIN_RECORD_BYTES = 64
"""[B] the file bytes one message is assumed to take at least, for preallocation."""

NS_MAX = 2**63 - 1
"""Largest time stamp [ns] an ``int64`` holds (the year 2262)."""

_STEP = 1 << 16


class InflateError(ValueError):
    """Compressed data that cannot (or must not) be decompressed; the reason is the message."""


class InflateBudget:
    """The bytes one file may still inflate to (see :data:`MAX_RATIO`)."""

    def __init__(self, file_bytes: int) -> None:
        self.file_bytes = file_bytes
        self.total = max(file_bytes * MAX_RATIO, MIN_BUDGET)
        self.left = self.total
        self._zstd: Any = None  # one decompression context per file (creating one costs 9 us)

    def limit(self, declared: int | None = None) -> int:
        """Largest output [B] of the next chunk; an :class:`InflateError` when the chunk
        ``declared`` more than that."""
        limit = min(self.left, MAX_CHUNK)
        if declared is not None and declared > limit:
            raise InflateError(
                f"declares {declared} uncompressed bytes, more than the {limit} a file of "
                f"{self.file_bytes} bytes may inflate to (a damaged size field or a "
                "decompression bomb)"
            )
        return limit if declared is None else declared

    def inflate(
        self, kind: str, raw: bytes, declared: int | None = None, complete: bool = True
    ) -> bytes:
        """Decompress ``raw`` (``kind``: ``zstd``, ``lz4``, ``bz2``, or ``none``/``""``).

        The output is at most :meth:`limit` bytes, however the stream is built.
        ``complete`` False reads a cut-off stream: whatever decodes before the cut
        (or the first error) is returned instead of an error.  When ``complete`` and
        a size is ``declared``, an output of any other length is an
        :class:`InflateError`.
        """
        if kind in ("", "none"):
            return raw
        if kind != "zstd" and kind not in _STREAMS:
            raise InflateError(f"unsupported compression {kind!r}")
        limit = self.limit(declared)
        # a declared size is read in one call (a chunk of 64 KiB: 25 us instead of 150 us in
        # 64 KiB steps); the limit is enforced either way
        first = declared + 1 if complete and declared is not None else _STEP
        try:
            if kind == "zstd":
                out = _zstd(raw, limit, self._zstd_context(), first)
            else:
                out = _STREAMS[kind](raw, limit)
        except _Partial as part:
            if not complete:
                out = part.data
            else:
                raise InflateError(f"{kind} data is damaged ({part.reason})") from None
        self.left -= len(out)
        if complete and declared is not None and len(out) != declared:
            raise InflateError(
                f"inflates to {len(out)} bytes, not the {declared} its header declares"
            )
        return out

    def _zstd_context(self) -> Any:
        if self._zstd is None:
            import zstandard

            self._zstd = zstandard.ZstdDecompressor()
        return self._zstd


class _Partial(Exception):
    """A decoder stopped: the output so far and why."""

    def __init__(self, data: bytes, reason: str) -> None:
        super().__init__(reason)
        self.data = data
        self.reason = reason


def _too_big(kind: str, limit: int) -> InflateError:
    return InflateError(f"{kind} data inflates past {limit} bytes (the bound for its size)")


def _zstd(raw: bytes, limit: int, ctx: Any, first: int = _STEP) -> bytes:
    """Inflate one zstd frame: ``first`` bytes at the first read, 64 KiB at a time after."""
    import zstandard

    reader = ctx.stream_reader(raw)
    out, head = bytearray(), b""
    try:
        head = reader.read(min(first, limit + 1))
        if len(head) > limit:
            raise _too_big("zstd", limit)
        b = reader.read(min(_STEP, limit + 1 - len(head))) if head else b""
        if not b:  # the whole frame in one call: no copy
            return bytes(head)
        out += head
        out += b
        while len(out) <= limit and (b := reader.read(min(_STEP, limit + 1 - len(out)))):
            out += b
        if len(out) > limit:
            raise _too_big("zstd", limit)
    except zstandard.ZstdError as err:
        raise _Partial(bytes(out or head), str(err)) from None
    return bytes(out)


class _Decompressor(Protocol):
    @property
    def eof(self) -> bool: ...

    @property
    def needs_input(self) -> bool: ...

    def decompress(self, data: bytes, max_length: int = -1) -> bytes: ...


def _incremental(
    kind: str, dec: _Decompressor, raw: bytes, limit: int, errors: tuple[type[Exception], ...]
) -> bytes:
    """Drive an lz4/bz2 decompressor object ``max_length`` bytes at a time."""
    out = bytearray()
    data = raw
    try:
        while True:
            b = dec.decompress(data, max_length=min(_STEP, limit + 1 - len(out)))
            data = b""
            out += b
            if len(out) > limit:
                raise _too_big(kind, limit)
            if dec.eof or (not b and dec.needs_input):
                break
    except InflateError:
        raise
    except errors as err:
        raise _Partial(bytes(out), str(err) or type(err).__name__) from None
    if not dec.eof:
        raise _Partial(bytes(out), "the compressed stream ends early")
    return bytes(out)


def _lz4(raw: bytes, limit: int) -> bytes:
    import lz4.frame  # type: ignore[import-untyped]

    return _incremental("lz4", lz4.frame.LZ4FrameDecompressor(), raw, limit, (RuntimeError,))


def _bz2(raw: bytes, limit: int) -> bytes:
    import bz2

    return _incremental("bz2", bz2.BZ2Decompressor(), raw, limit, (OSError, ValueError, EOFError))


_STREAMS = {"lz4": _lz4, "bz2": _bz2}  # zstd: :func:`_zstd`, with the budget's context


def capacity_hint(declared: int | None, file_bytes: int) -> int | None:
    """A declared message count as a preallocation: at most one row per
    :data:`MIN_RECORD_BYTES` of the file (None when nothing usable is declared)."""
    if not isinstance(declared, int) or declared <= 0:
        return None
    return min(declared, max(file_bytes // MIN_RECORD_BYTES, 1024))


def in_ns_range(ns: int) -> bool:
    """Whether a time stamp [ns] fits an ``int64`` (and is not negative)."""
    return 0 <= ns <= NS_MAX


MIN_MESSAGE_BYTES = 16
"""[B] the least a message takes inflated (a time stamp and a length): the most
messages a file can hold is its inflate budget over this."""


def most_messages(file_bytes: int) -> int:
    """Most messages a file of ``file_bytes`` can hold (a declared count above is damage)."""
    return InflateBudget(file_bytes).total // MIN_MESSAGE_BYTES


@dataclass(frozen=True)
class Shortfall:
    """Topics with fewer messages read than the file declares (and counts it cannot hold)."""

    source: str
    missing: dict[str, tuple[int, int]]  # topic -> (read, declared)
    impossible: dict[str, int]  # topic -> a declared count past :func:`most_messages`
    file_bytes: int = 0

    @property
    def lost(self) -> int:
        """Messages missing in all."""
        return sum(d - r for r, d in self.missing.values())

    def detail(self) -> str:
        """``/attitude 635 of 670, /imu 2538 of 2680``: read of declared, per topic."""
        return ", ".join(f"{t} {r} of {d}" for t, (r, d) in sorted(self.missing.items()))

    def text(self) -> str:
        """One warning line ("" when there is nothing to say)."""
        out = []
        if self.missing:
            out.append(
                f"{self.lost} message(s) fewer than {self.source} declares were read "
                f"({self.detail()}); the rest is lost or unreadable"
            )
        if self.impossible:
            parts = [f"{t} {d}" for t, d in sorted(self.impossible.items())]
            out.append(
                f"{self.source} declares more messages than a file of {self.file_bytes} bytes "
                f"can hold ({', '.join(parts)}): a damaged count, ignored"
            )
        return "; ".join(out)

    def numbers(self) -> dict[str, object]:
        """For ``metadata.extra``."""
        return {
            "source": self.source,
            "messages_lost": self.lost,
            "topics": {t: {"read": r, "declared": d} for t, (r, d) in self.missing.items()},
            "impossible": dict(self.impossible),
        }


def shortfall(
    read: Mapping[str, int], declared: Mapping[str, int], source: str, file_bytes: int
) -> Shortfall | None:
    """Topics whose ``read`` count is below the ``declared`` one, and declared counts a
    file of ``file_bytes`` cannot hold; None when there are neither."""
    most = most_messages(file_bytes)
    impossible = {t: int(d) for t, d in declared.items() if not 0 <= d <= most}
    missing = {
        t: (read.get(t, 0), int(d))
        for t, d in declared.items()
        if t not in impossible and read.get(t, 0) < d
    }
    if not missing and not impossible:
        return None
    return Shortfall(source, missing, impossible, file_bytes)


def embedded_roles(text: object, where: str, warnings: list[str]) -> dict[str, str]:
    """The JSON role -> topic map a flightlog writer embeds; {} (and a warning) if damaged."""
    try:
        roles = json.loads(text) if isinstance(text, (str, bytes)) else None
    except ValueError:
        roles = None
    if not isinstance(roles, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in roles.items()
    ):
        warnings.append(f"the role map in {where} is damaged (not a JSON table of names); ignored")
        return {}
    return dict(roles)
