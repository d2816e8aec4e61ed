"""Test helper: write a small PX4 ULog file message by message (struct, no flightlog code).

Follows the ULog file format spec (PX4-Autopilot ``docs/en/dev_log/ulog_file_format.md``):
a 16-byte header (``ULog`` 0x01 0x12 0x35, version 1, uint64 start time [us]), then
messages of ``uint16 msg_size, uint8 msg_type`` and ``msg_size`` payload bytes:
``B`` flag bits (first), ``F`` formats (``name:type field;...``), ``I`` info and
``P`` parameters (``uint8 key_len, "type name", value``), and in the data section
``A`` add-logged-message (``uint8 multi_id, uint16 msg_id, name``), ``D`` data
(``uint16 msg_id`` then the packed fields) and ``L`` logged text (``uint8 level``
as the ASCII digit, ``uint64 timestamp``, text).  pyulog reads it back (the tests
that use it assert so).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

MAGIC = b"ULog\x01\x12\x35"
CODE = {"uint64_t": "Q", "float": "f", "int32_t": "i", "uint8_t": "B"}


class Writer:
    """Definitions first (:meth:`format`, :meth:`info`, :meth:`param`), then data."""

    def __init__(self, start_us: int = 0) -> None:
        self.out = bytearray(MAGIC + bytes([1]) + struct.pack("<Q", start_us))
        self._msg("B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        self.formats: dict[str, str] = {}
        self.ids: dict[str, int] = {}

    def _msg(self, kind: str, payload: bytes) -> None:
        self.out += struct.pack("<HB", len(payload), ord(kind)) + payload

    def format(self, name: str, fields: list[tuple[str, str, int]]) -> None:
        """``fields``: (type, name, array length; 0 for a scalar), timestamp first."""
        text = "".join(f"{t}{f'[{n}]' if n else ''} {f};" for t, f, n in fields)
        self._msg("F", f"{name}:{text}".encode())
        self.formats[name] = "<" + "".join(f"{n or ''}{CODE[t]}" for t, _, n in fields)

    def _keyed(self, kind: str, type_: str, key: str, value: bytes) -> None:
        k = f"{type_} {key}".encode()
        self._msg(kind, bytes([len(k)]) + k + value)

    def info(self, key: str, text: str) -> None:
        v = text.encode()
        self._keyed("I", f"char[{len(v)}]", key, v)

    def param(self, name: str, value: float) -> None:
        self._keyed("P", "float", name, struct.pack("<f", value))

    def add(self, name: str) -> None:
        self.ids[name] = len(self.ids)
        self._msg("A", struct.pack("<BH", 0, self.ids[name]) + name.encode())

    def data(self, name: str, *values: float) -> None:
        self._msg("D", struct.pack("<H", self.ids[name]) + struct.pack(self.formats[name], *values))

    def text(self, t_us: int, message: str, level: int = 6) -> None:
        self._msg("L", struct.pack("<BQ", ord(str(level)), t_us) + message.encode())

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.out))
        return path


R_NED_ENU = Rotation.from_matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
R_FLU_FRD = Rotation.from_matrix(np.diag([1.0, -1.0, -1.0]))


def imu_log(
    path: Path,
    t: np.ndarray,
    gyro_flu: np.ndarray,
    acc_flu: np.ndarray,
    q_enu_flu: np.ndarray,
    params: dict[str, float],
    texts: list[tuple[int, str]],
) -> Path:
    """``sensor_combined`` and ``vehicle_attitude`` from an ENU/FLU IMU (turned to PX4's
    NED/FRD here, with scipy), the given parameters and logged texts (sample index, text)."""
    w = Writer()
    w.format("sensor_combined", [("uint64_t", "timestamp", 0), ("float", "gyro_rad", 3),
                                 ("float", "accelerometer_m_s2", 3)])  # fmt: skip
    w.format("vehicle_attitude", [("uint64_t", "timestamp", 0), ("float", "q", 4)])
    w.info("sys_name", "PX4")
    for name, value in params.items():
        w.param(name, value)
    w.add("sensor_combined")
    w.add("vehicle_attitude")
    frd = np.array([1.0, -1.0, -1.0])
    r = R_NED_ENU * Rotation.from_quat(q_enu_flu[:, [1, 2, 3, 0]]) * R_FLU_FRD
    q = r.as_quat()[:, [3, 0, 1, 2]]
    at = dict(texts)
    for i, ti in enumerate(t):
        tu = 1_000_000 + round(float(ti) * 1e6)
        w.data("sensor_combined", tu, *(gyro_flu[i] * frd), *(acc_flu[i] * frd))
        w.data("vehicle_attitude", tu, *q[i])
        if i in at:
            w.text(tu, at[i])
    return w.save(path)
