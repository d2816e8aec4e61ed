"""Batched numpy decoding of fixed-block ROS messages (ROS 2 CDR and ROS 1).

Why: IMU and attitude are the high-rate streams (200 Hz to kHz; 200k-message
logs are normal), and a per-message deserializer costs about 7 us per IMU
message (rosbags ``deserialize_cdr``; mcap-ros2-support is about 18 us), which
alone caps an import near the bare ``AnyReader`` + ``deserialize`` loop's
~100k msgs/s.  A standard ``sensor_msgs/Imu`` or
``geometry_msgs/QuaternionStamped`` payload has one variable-length field,
the header's ``frame_id``; after it comes a block of float64 values at a fixed
offset (:class:`MessageBlock`: 37 for Imu, 4 for QuaternionStamped, 7 for PoseStamped;
Odometry has a second string, its child_frame_id, then 85).  So a
batch of payloads of equal length and equal frame_id length is one ``(n, L)``
byte matrix from which every field is a strided view
(``benchmarks/bench_import.py`` measures the difference).

Only the standard definitions are decoded this way (:func:`fast_decode`
checks the definition's RIHS01 / MD5 hash); payloads that do not fit the
expected layout (big-endian CDR, odd padding) are reported back so the caller
decodes them the generic way.  Rows are those of the generic extractors in
:mod:`flightlog.importers.ros.decode` (quaternions reordered ``(x, y, z, w)`` -> ``(w, x, y, z)``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from flightlog.importers.ros.decode import KIND_COLUMNS, normalize_type

I64 = npt.NDArray[np.int64]
F64 = npt.NDArray[np.float64]
B = npt.NDArray[np.bool_]

HEADER_MIN = 16
"""Bytes every payload has before its frame_id: CDR encapsulation or ROS 1 seq, then
stamp and the frame_id length."""


@dataclass(frozen=True, slots=True)
class MessageBlock:
    """A standard message type: a header, then ``n_doubles`` float64 values.

    ``to_rows`` maps the ``(n, n_doubles)`` values to ``(n, width)`` rows of the
    kind's columns (:data:`flightlog.importers.ros.decode.KIND_COLUMNS`), exactly as the generic
    extractor.
    """

    msgtype: str
    kind: str
    rihs01: str
    md5: str
    n_doubles: int
    to_rows: Callable[[F64], F64]
    strings: int = 1
    """Strings before the float block: the header's ``frame_id``, and for ``Odometry`` its
    ``child_frame_id``."""

    @property
    def width(self) -> int:
        """Columns per row."""
        return len(KIND_COLUMNS[self.kind])


def _imu_rows(d: F64) -> F64:
    """Imu (orientation 4, cov 9, gyro 3, cov 9, acc 3, cov 9) -> acc, gyro, q_wxyz, q_ok."""
    r = np.empty((len(d), 11))
    r[:, 0:3] = d[:, 25:28]  # linear_acceleration
    r[:, 3:6] = d[:, 13:16]  # angular_velocity
    r[:, 6] = d[:, 3]  # w  (ROS x, y, z, w -> w, x, y, z)
    r[:, 7:10] = d[:, 0:3]
    r[:, 10] = d[:, 4] != -1.0  # orientation_covariance[0] == -1: no orientation
    return r


def _quat_rows(d: F64) -> F64:
    """QuaternionStamped (x, y, z, w) -> q_wxyz, z (NaN)."""
    r = np.empty((len(d), 5))
    r[:, 0] = d[:, 3]
    r[:, 1:4] = d[:, 0:3]
    r[:, 4] = np.nan
    return r


def _pose_rows(d: F64) -> F64:
    """PoseStamped (position 3, orientation x, y, z, w) -> q_wxyz, z (position.z)."""
    r = np.empty((len(d), 5))
    r[:, 0] = d[:, 6]
    r[:, 1:4] = d[:, 3:6]
    r[:, 4] = d[:, 2]
    return r


def _odom_rows(d: F64) -> F64:
    """Odometry (pose 7, cov 36, twist linear 3, angular 3, cov 36) -> q_wxyz, z, v_xyz."""
    r = np.empty((len(d), 8))
    r[:, 0:5] = _pose_rows(d[:, 0:7])
    r[:, 5:8] = d[:, 43:46]  # twist.twist.linear
    return r


IMU = MessageBlock(
    "sensor_msgs/msg/Imu",
    "imu",
    rihs01="RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    md5="6a62c6daae103f4ff57a132d6f95cec2",
    n_doubles=37,
    to_rows=_imu_rows,
)
QUATERNION_STAMPED = MessageBlock(
    "geometry_msgs/msg/QuaternionStamped",
    "quat",
    rihs01="RIHS01_381add86c6c3160644d228ca342182c7fd6c7fab11c7a85ad817a9cc22dbac6e",
    md5="e57f1e547e0e1fd13504588ffc8334e2",
    n_doubles=4,
    to_rows=_quat_rows,
)
POSE_STAMPED = MessageBlock(
    "geometry_msgs/msg/PoseStamped",
    "pose",
    rihs01="RIHS01_10f3786d7d40fd2b54367835614bff85d4ad3b5dab62bf8bca0cc232d73b4cd8",
    md5="d3812c3cbc69362b77dc0b19b345f8f5",
    n_doubles=7,
    to_rows=_pose_rows,
)
ODOMETRY = MessageBlock(
    "nav_msgs/msg/Odometry",
    "odom",
    rihs01="RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    md5="cd5e73d190d741a2f92e81eda573aca7",
    n_doubles=85,
    to_rows=_odom_rows,
    strings=2,
)
BLOCKS: dict[str, MessageBlock] = {
    normalize_type(b.msgtype): b for b in (IMU, QUATERNION_STAMPED, POSE_STAMPED, ODOMETRY)
}
"""By normalised type name (``pkg/Type``); the hashes are those rosbags computes for the
standard definitions (``hash_rihs01``, ``generate_msgdef(..., ros_version=1)``)."""


@dataclass(frozen=True, slots=True)
class FastDecode:
    """How a channel is batch-decoded: its message block and payload encoding
    (``"cdr"``, ROS 2, or ``"ros1"``)."""

    block: MessageBlock
    encoding: str


def has_block(msgtype: str) -> bool:
    """Whether ``msgtype`` (any spelling) has a fixed-block layout (worth hashing its schema)."""
    return normalize_type(msgtype) in BLOCKS


def fast_decode(msgtype: str, digest: str) -> FastDecode | None:
    """The batched decoding of ``msgtype`` when ``digest`` is its standard definition's hash:
    a ROS 2 RIHS01 (payloads are CDR) or a ROS 1 MD5 (payloads are ROS 1); None otherwise.
    """
    block = BLOCKS.get(normalize_type(msgtype))
    if block is None:
        return None
    if digest == block.rihs01:
        return FastDecode(block, "cdr")
    if digest == block.md5:
        return FastDecode(block, "ros1")
    return None


def _u32(a: npt.NDArray[np.uint8], start: int) -> I64:
    """Little-endian uint32 column at byte ``start`` of every row of ``a``."""
    return np.ascontiguousarray(a[:, start : start + 4]).view("<u4")[:, 0].astype(np.int64)


def _u32_at(a: npt.NDArray[np.uint8], pos: I64) -> tuple[I64, B]:
    """Little-endian uint32 at byte ``pos[i]`` of row ``i`` (rows differ), and where it is
    inside the row (elsewhere the value is 0)."""
    length = a.shape[1]
    inside = (pos >= 0) & (pos + 4 <= length)
    at = np.where(inside, pos, 0)[:, None] + np.arange(4)
    b = np.take_along_axis(a, np.minimum(at, length - 1), axis=1).astype(np.int64)
    value = b[:, 0] | (b[:, 1] << 8) | (b[:, 2] << 16) | (b[:, 3] << 24)
    return np.where(inside, value, 0), inside


def _layout(
    a: npt.NDArray[np.uint8], encoding: str, block: int, strings: int = 1
) -> tuple[I64, I64, B]:
    """Header stamp [ns], offset of the float block (``block`` bytes), which rows fit;
    ``strings``: the strings before the block (the frame_id, then any more)."""
    n, length = a.shape
    if length < HEADER_MIN + block:
        return np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, bool)
    if encoding == "cdr":
        ok = (a[:, 0] == 0) & (a[:, 1] == 1)  # CDR_LE encapsulation
        sec = np.ascontiguousarray(a[:, 4:8]).view("<i4")[:, 0].astype(np.int64)
        nsec = _u32(a, 8)
        end = 16 + _u32(a, 12)  # the frame_id's length includes its terminating NUL
        for _ in range(strings - 1):  # CDR aligns relative to the 4-byte encapsulation header
            at = 4 + (end - 4 + 3) // 4 * 4
            strlen, inside = _u32_at(a, at)
            ok &= inside
            end = at + 4 + strlen
        off = 4 + (end - 4 + 7) // 8 * 8
    else:  # ROS 1: seq, secs, nsecs, frame_id (no NUL, no alignment)
        ok = np.ones(n, bool)
        sec = _u32(a, 4)
        nsec = _u32(a, 8)
        off = 16 + _u32(a, 12)
        for _ in range(strings - 1):
            strlen, inside = _u32_at(a, off)
            ok &= inside
            off = off + 4 + strlen
    return sec * 1_000_000_000 + nsec, off, ok & (off + block == length)


def decode_matrix(a: npt.NDArray[np.uint8], fast: FastDecode) -> tuple[I64, F64, B]:
    """Decode ``n`` standard payloads of one length ``L``, the rows of ``a`` (``(n, L)``).

    Returns
    -------
    stamp_ns : (n,) header stamps [ns].
    rows : (n, width) the kind's columns (see :class:`MessageBlock`).
    ok : (n,) rows decoded; the others are garbage and must be decoded generically.
    """
    block = fast.block
    nbytes = 8 * block.n_doubles
    n, length = a.shape
    st, _, fits = _layout(a, fast.encoding, nbytes, block.strings)
    # a row fits when its float block ends the payload: it starts at length - nbytes
    if fits.all():  # the float block read in place (rows contiguous): no copy of the payloads
        tail = a[:, length - nbytes :]
        d = tail.view("<f8") if a.strides[1] == 1 else np.ascontiguousarray(tail).view("<f8")
        return st, block.to_rows(d), fits
    stamps = np.zeros(n, np.int64)
    rows = np.full((n, block.width), np.nan)
    if fits.any():
        d = np.ascontiguousarray(a[fits, length - nbytes :]).view("<f8")
        rows[fits] = block.to_rows(d)
        stamps[fits] = st[fits]
    return stamps, rows, fits


def decode_batch(payloads: Sequence[bytes], fast: FastDecode) -> tuple[I64, F64, B]:
    """Decode a batch of standard payloads of ``fast.block``'s type (any lengths).

    Parameters
    ----------
    payloads : n raw messages.
    fast : the message block and the payload encoding.

    Returns
    -------
    ``(stamp_ns, rows, ok)`` as :func:`decode_matrix`, in the order of ``payloads``.
    """
    n = len(payloads)
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
    uniq = np.unique(lengths)
    if len(uniq) == 1:
        a = np.frombuffer(b"".join(payloads), np.uint8).reshape(n, int(uniq[0]))
        return decode_matrix(a, fast)
    stamps = np.zeros(n, np.int64)
    rows = np.full((n, fast.block.width), np.nan)
    ok = np.zeros(n, bool)
    for length in uniq:
        idx = np.flatnonzero(lengths == length)
        blob = b"".join([payloads[i] for i in idx.tolist()])
        a = np.frombuffer(blob, np.uint8).reshape(len(idx), int(length))
        stamps[idx], rows[idx], ok[idx] = decode_matrix(a, fast)
    return stamps, rows, ok


class Batcher:
    """Collects raw payloads of one channel and decodes them ``batch`` at a time into a sink.

    ``emit(log_ns, stamp_ns, rows)`` receives decoded blocks in arrival order;
    payloads that do not fit the fixed layout are decoded one by one by
    ``fallback(payload) -> (stamp_ns, row)`` (the generic path) in their place, or
    dropped when it returns None (undecodable).  Payloads come one at a time
    (:meth:`add`, also the batcher's call) or as blocks of equal-length payloads
    (:meth:`add_block`, from the MCAP scan's runs).
    """

    def __init__(
        self,
        fast: FastDecode,
        emit: Callable[[I64, I64, F64], None],
        fallback: Callable[[bytes], tuple[int, tuple[float, ...]] | None],
        batch: int = 8192,
    ) -> None:
        self.fast = fast
        self._emit = emit
        self._fallback = fallback
        self._batch = batch
        self._t: list[int] = []
        self._d: list[bytes] = []
        self._blocks: list[tuple[I64, npt.NDArray[np.uint8]]] = []
        self._queued = 0  # rows in ``_blocks``
        self.on_first: Callable[[bytes], None] | None = None
        """Called once with the first payload (e.g. to read its frame_id), then dropped."""

    def add(self, log_ns: int, payload: bytes) -> None:
        """Queue one message (decoded at the next full batch or :meth:`flush`)."""
        self._t.append(log_ns)
        self._d.append(payload)
        if len(self._t) >= self._batch:
            self.flush()

    __call__ = add

    def add_block(self, log_ns: I64, payloads: npt.NDArray[np.uint8]) -> None:
        """Queue ``k`` messages of one length: ``(k,)`` log times [ns], ``(k, length)`` bytes
        (a view; kept until decoded)."""
        if self._t:  # single messages queued before: keep the order
            self.flush()
        self._blocks.append((log_ns, payloads))
        self._queued += len(log_ns)
        if self._queued >= self._batch:
            self._flush_blocks()

    def flush(self) -> None:
        """Decode everything queued."""
        self._flush_blocks()
        if not self._t:
            return
        if self.on_first is not None:
            self.on_first(bytes(self._d[0]))
            self.on_first = None
        t = np.asarray(self._t, dtype=np.int64)
        self._finish(t, self._d, *decode_batch(self._d, self.fast))
        self._t.clear()
        self._d.clear()

    def _flush_blocks(self) -> None:
        """Decode the queued blocks, one matrix per run of blocks of equal length."""
        blocks, self._blocks, self._queued = self._blocks, [], 0
        if blocks and self.on_first is not None:
            self.on_first(blocks[0][1][0].tobytes())
            self.on_first = None
        i = 0
        while i < len(blocks):
            j = i + 1
            width = blocks[i][1].shape[1]
            while j < len(blocks) and blocks[j][1].shape[1] == width:
                j += 1
            part = blocks[i:j]
            a = part[0][1] if len(part) == 1 else np.concatenate([b for _, b in part])
            t = part[0][0] if len(part) == 1 else np.concatenate([t for t, _ in part])
            self._finish(t, a, *decode_matrix(a, self.fast))
            i = j

    def _finish(
        self,
        t: I64,
        payloads: Sequence[bytes] | npt.NDArray[np.uint8],
        stamps: I64,
        rows: F64,
        ok: B,
    ) -> None:
        """Fall back for the rows that did not fit, then emit."""
        if not ok.all():
            for i in np.flatnonzero(~ok).tolist():
                p = payloads[i]
                decoded = self._fallback(p.tobytes() if isinstance(p, np.ndarray) else bytes(p))
                if decoded is not None:
                    stamps[i], rows[i] = decoded
                    ok[i] = True
            t, stamps, rows = t[ok], stamps[ok], rows[ok]
        self._emit(t, stamps, rows)
