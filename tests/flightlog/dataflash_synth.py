"""Test helper: write small binary DataFlash logs record by record (struct, no flightlog code).

A record is ``A3 95 <type>`` and the little-endian fields of its format; a FMT
record (type 128) defines a type's name, length, format characters and column
names.  :func:`throw_log` writes an ArduCopter Throw-mode flight: still on the
ground, armed in THROW (mode 18), thrown (a 0.6 s free fall while it tumbles),
switched to LOITER by ``THROW_COMPLETE``, with IMU, ATT, XKQ, CTUN, RCOU,
THRO, MODE, MSG, PARM and FMTU/UNIT/MULT records as ArduCopter 4.x logs them.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np

HEAD = b"\xa3\x95"
STRUCT = {  # DataFlash format character -> struct code
    "b": "b", "B": "B", "h": "h", "H": "H", "i": "i", "I": "I", "f": "f", "d": "d",
    "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H", "e": "i", "E": "I", "L": "i",
    "M": "B", "q": "q", "Q": "Q",
}  # fmt: skip


class Writer:
    """Collects records; :meth:`define` a type, then :meth:`add` rows of it."""

    def __init__(self) -> None:
        self.out = bytearray()
        self.types: dict[str, tuple[int, str]] = {}
        self.define(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def define(self, type_id: int, name: str, fmt: str, columns: str) -> None:
        length = 3 + struct.calcsize("<" + "".join(STRUCT[c] for c in fmt))
        self.out += (
            HEAD
            + bytes([128])
            + struct.pack(
                "<BB4s16s64s", type_id, length, name.encode(), fmt.encode(), columns.encode()
            )
        )
        self.types[name] = (type_id, fmt)

    def add(self, name: str, *values: object) -> None:
        type_id, fmt = self.types[name]
        packed = [v.encode() if isinstance(v, str) else v for v in values]
        self.out += (
            HEAD + bytes([type_id]) + struct.pack("<" + "".join(STRUCT[c] for c in fmt), *packed)
        )

    def raw(self, data: bytes) -> None:
        self.out += data

    def save(self, path: Path) -> Path:
        path.write_bytes(bytes(self.out))
        return path


def euler_to_quat_zyx(yaw: float, pitch: float, roll: float) -> tuple[float, ...]:
    """Scalar-first quaternion of intrinsic ZYX angles (written out, independent of flightlog)."""
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def throw_log(path: Path, rate: float = 400.0) -> Path:
    """The Throw-mode flight described in the module docstring; returns ``path``."""
    w = Writer()
    w.define(129, "UNIT", "QbZ", "TimeUS,Id,Label")
    w.define(130, "MULT", "Qbd", "TimeUS,Id,Mult")
    w.define(131, "FMTU", "QBNN", "TimeUS,FmtType,UnitIds,MultIds")
    w.define(132, "PARM", "QNff", "TimeUS,Name,Value,Default")
    w.define(133, "MSG", "QZ", "TimeUS,Message")
    w.define(134, "MODE", "QMBB", "TimeUS,Mode,ModeNum,Rsn")
    w.define(
        135,
        "IMU",
        "QBffffffIIfBBHH",
        "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz",
    )
    w.define(136, "ATT", "QffffffB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,AEKF")
    w.define(137, "XKQ", "QBffff", "TimeUS,C,Q1,Q2,Q3,Q4")
    w.define(
        138,
        "CTUN",
        "Qffffffefffhh",
        "TimeUS,ThI,ABst,ThO,ThH,DAlt,Alt,BAlt,DSAlt,SAlt,TAlt,DCRt,CRt",
    )
    w.define(139, "RCOU", "QHHHHHHHHHHHHHH", "TimeUS," + ",".join(f"C{i}" for i in range(1, 15)))
    w.define(140, "THRO", "QBffffbbbb", "TimeUS,Stage,Vel,VelZ,Acc,AccEfZ,Throw,AttOk,HgtOk,PosOk")
    for uid, label in (("s", "s"), ("#", "instance"), ("-", ""), ("E", "rad/s"), ("k", "deg/s"),
                       ("o", "m/s/s"), ("d", "deg"), ("m", "m"), ("n", "m/s")):  # fmt: skip
        w.add("UNIT", 0, ord(uid), label)
    for mid, mult in (("-", 0.0), ("0", 1.0), ("B", 1e-2), ("F", 1e-6)):
        w.add("MULT", 0, ord(mid), mult)
    # the gyro is logged in deg/s here (FMTU says so): the importer must convert it
    w.add("FMTU", 0, 135, "s#kkkooo-------", "F--------------")
    w.add("FMTU", 0, 136, "sdddddd-", "F-------")
    w.add("FMTU", 0, 137, "s#----", "F-----")
    w.add("FMTU", 0, 138, "s----mmmmmmnn", "F----000000BB")
    w.add("FMTU", 0, 140, "s-nnoo----", "F-0000----")
    w.add("MSG", 1000, "ArduCopter V4.5.7 (2a3dc4b7)")
    w.add("MSG", 1000, "Frame: QUAD/X")
    for name, value in (("AHRS_EKF_TYPE", 3), ("EK3_IMU_MASK", 3), ("MOT_PWM_MIN", 1100),
                        ("MOT_PWM_MAX", 1900), ("LOG_BITMASK", 180222), ("THROW_NEXTMODE", 5),
                        *((f"SERVO{i}_FUNCTION", 32 + i) for i in range(1, 5))):  # fmt: skip
        w.add("PARM", 2000, name, float(value), float(value))
    w.add("MODE", 500_000, 0, 0, 1)  # STABILIZE by RC
    n = int(4.0 * rate)
    t_us = (1_000_000 + np.arange(n) * (1e6 / rate)).astype(np.int64)
    t = (t_us - t_us[0]) * 1e-6
    release, landing = 1.5, 2.1
    falling = (t >= release) & (t < landing)
    roll = np.where(falling, 6.0 * (t - release), 0.0)  # tumbles, then level again
    stage = np.select([t < 1.0, t < release, falling], [0, 1, 3], default=5)
    for i in range(n):
        tu = int(t_us[i])
        if i == int(1.0 * rate):
            w.add("MODE", tu, 18, 18, 2)  # THROW by GCS
        if i == int(2.5 * rate):
            w.add("MODE", tu, 5, 5, 16)  # LOITER by THROW_COMPLETE
        r = float(roll[i])
        fall = bool(falling[i])
        gyro_x = 6.0 if fall else 0.0  # rad/s about body x
        g = 0.0 if fall else -9.80665  # FRD: level at rest reads (0, 0, -g)
        acc = (0.0, g * math.sin(r), g * math.cos(r))
        for inst, bias in ((0, 0.0), (1, 0.01)):
            w.add("IMU", tu + inst, inst, math.degrees(gyro_x) + bias, 0.0, 0.0, *acc,
                  0, 0, 25.0, 1, 1, 400, 400)  # fmt: skip
        if i % 4 == 0:
            q = euler_to_quat_zyx(0.3, 0.0, r)
            w.add("ATT", tu + 2, 0.0, math.degrees(r), 0.0, 0.0, 0.0, math.degrees(0.3), 3)
            w.add("XKQ", tu + 3, 0, *q)
            w.add("XKQ", tu + 3, 1, *q)
            dt = max(0.0, min(float(t[i]), landing) - release)
            z = 1.5 + 2.0 * dt - 4.9 * dt**2
            w.add("CTUN", tu + 4, 0.0, 0.0, 0.0, 0.0, z, z, round(z * 100), 0.0, 0.0, 0.0, 0, 0)
            pwm = 1100 if t[i] < release else 1500
            w.add("RCOU", tu + 5, pwm, pwm, pwm, pwm, *([0] * 10))
            w.add("THRO", tu + 6, int(stage[i]), 0.0, 0.0, 9.8, 0.0, int(fall), 1, 1, 1)
    w.add("MSG", int(t_us[-1]), "Throw height achieved, good position")
    return w.save(path)
