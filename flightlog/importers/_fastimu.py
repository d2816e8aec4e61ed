"""Batched numpy decoding of ``sensor_msgs/Imu`` payloads (ROS 2 CDR and ROS 1).

Why: IMU is the one high-rate stream (200 Hz to kHz; 200k-message logs are
normal), and a per-message deserializer costs about 7 us per IMU message
(rosbags ``deserialize_cdr``; mcap-ros2-support is about 18 us), which alone
caps an import near the bare ``AnyReader`` + ``deserialize`` loop's ~100k
msgs/s.  A standard Imu payload has one variable-length field, the header's
``frame_id``; after it come 37 float64 values at a fixed offset (orientation,
its covariance, angular velocity, covariance, linear acceleration,
covariance).  So a batch of payloads of equal length and equal frame_id length
is one ``(n, L)`` byte matrix from which every field is a strided view
(``benchmarks/bench_import.py`` measures the difference).

Only the standard definition is decoded this way (callers check the schema
hash); payloads that do not fit the expected layout (big-endian CDR, odd
padding) are reported back so the caller decodes them the generic way.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt

N_DOUBLES = 37
"""float64 fields after the header: orientation 4, cov 9, gyro 3, cov 9, acc 3, cov 9."""

BLOCK = 8 * N_DOUBLES
ROS2_IMU_RIHS01 = "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b"
ROS1_IMU_MD5 = "6a62c6daae103f4ff57a132d6f95cec2"

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]
B = npt.NDArray[np.bool_]


def _u32(a: npt.NDArray[np.uint8], start: int) -> npt.NDArray[np.int64]:
    """Little-endian uint32 column at byte ``start`` of every row of ``a``."""
    return np.ascontiguousarray(a[:, start : start + 4]).view("<u4")[:, 0].astype(np.int64)


def _layout(a: npt.NDArray[np.uint8], encoding: str) -> tuple[I64, I64, B]:
    """Header stamp [ns], offset of the float block, and which rows fit the layout."""
    n, length = a.shape
    if encoding == "cdr":
        if length < 16 + BLOCK:
            return np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, bool)
        little = (a[:, 0] == 0) & (a[:, 1] == 1)  # CDR_LE encapsulation
        sec = np.ascontiguousarray(a[:, 4:8]).view("<i4")[:, 0].astype(np.int64)
        nsec = _u32(a, 8)
        strlen = _u32(a, 12)  # includes the terminating NUL
        # CDR aligns 8-byte fields relative to the end of the 4-byte encapsulation header
        off = 4 + (12 + strlen + 7) // 8 * 8
        fits = little & (off + BLOCK == length)
    else:  # ROS 1: seq, secs, nsecs, frame_id (no NUL, no alignment)
        if length < 16 + BLOCK:
            return np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, bool)
        sec = _u32(a, 4)
        nsec = _u32(a, 8)
        off = 16 + _u32(a, 12)
        fits = off + BLOCK == length
    return sec * 1_000_000_000 + nsec, off, fits


def decode_imu(payloads: list[bytes], encoding: str) -> tuple[I64, F64, B]:
    """Decode a batch of standard ``sensor_msgs/Imu`` payloads.

    Parameters
    ----------
    payloads : n raw messages.
    encoding : ``"cdr"`` (ROS 2) or ``"ros1"``.

    Returns
    -------
    stamp_ns : (n,) header stamps [ns].
    rows : (n, 11) ``acc_xyz [m/s^2], gyro_xyz [rad/s], q_wxyz, q_ok`` (q_ok 0 when
        ``orientation_covariance[0] == -1``, i.e. no orientation).
    ok : (n,) rows decoded; the others are garbage and must be decoded generically.
    """
    n = len(payloads)
    stamps = np.zeros(n, np.int64)
    rows = np.full((n, 11), np.nan)
    ok = np.zeros(n, bool)
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
    uniq = np.unique(lengths)
    for length in uniq:
        idx = np.flatnonzero(lengths == length) if len(uniq) > 1 else np.arange(n)
        blob = b"".join(payloads) if len(uniq) == 1 else b"".join([payloads[i] for i in idx])
        a = np.frombuffer(blob, np.uint8).reshape(len(idx), int(length))
        st, off, fits = _layout(a, encoding)
        for o in np.unique(off[fits]):
            sel = fits & (off == o)
            d = np.ascontiguousarray(a[sel, o : o + BLOCK]).view("<f8")
            r = rows[idx[sel]]
            r[:, 0:3] = d[:, 25:28]  # linear_acceleration
            r[:, 3:6] = d[:, 13:16]  # angular_velocity
            r[:, 6] = d[:, 3]  # w  (ROS x, y, z, w -> w, x, y, z)
            r[:, 7:10] = d[:, 0:3]
            r[:, 10] = d[:, 4] != -1.0  # orientation_covariance[0]
            rows[idx[sel]] = r
            stamps[idx[sel]] = st[sel]
            ok[idx[sel]] = True
    return stamps, rows, ok


class ImuBatcher:
    """Collects raw Imu payloads and decodes them ``batch`` at a time into a sink.

    ``emit(log_ns, stamp_ns, rows)`` receives decoded blocks in arrival order;
    payloads that do not fit the fixed layout are decoded one by one by
    ``fallback(payload) -> (stamp_ns, row)`` (the generic path) in their place, or
    dropped when it returns None (undecodable).
    """

    def __init__(
        self,
        encoding: str,
        emit: Callable[[I64, I64, F64], None],
        fallback: Callable[[bytes], tuple[int, tuple[float, ...]] | None],
        batch: int = 8192,
    ) -> None:
        self.encoding = encoding
        self._emit = emit
        self._fallback = fallback
        self._batch = batch
        self._t: list[int] = []
        self._d: list[bytes] = []

    def add(self, log_ns: int, payload: bytes) -> None:
        """Queue one message (decoded at the next full batch or :meth:`flush`)."""
        self._t.append(log_ns)
        self._d.append(payload)
        if len(self._t) >= self._batch:
            self.flush()

    def flush(self) -> None:
        """Decode everything queued."""
        if not self._t:
            return
        t = np.asarray(self._t, dtype=np.int64)
        stamps, rows, ok = decode_imu(self._d, self.encoding)
        if not ok.all():
            for i in np.flatnonzero(~ok):
                decoded = self._fallback(bytes(self._d[i]))
                if decoded is not None:
                    stamps[i], rows[i] = decoded
                    ok[i] = True
            t, stamps, rows = t[ok], stamps[ok], rows[ok]
        self._emit(t, stamps, rows)
        self._t.clear()
        self._d.clear()
