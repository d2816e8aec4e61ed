"""DataFlash messages -> canonical streams: which message feeds which role, in SI, ENU/FLU.

Sources are named ``NAME``, ``NAME[INSTANCE]`` (a message with an instance
column, e.g. ``IMU[1]``, ``XKQ[0]`` = EKF3 core 0) and, for a scalar,
``NAME.FIELD`` (``BARO[0].Alt``); ``--topic ROLE=SOURCE`` picks one.

* ``imu`` <- ``IMU`` (every instance: ``IMU``/``IMU2``/``IMU3`` in old logs,
  an ``I`` column in new ones): ``GyrX..Z`` [rad/s] and ``AccX..Z`` [m/s^2,
  specific force: ArduPilot reads (0, 0, -g) level at rest in FRD], body FRD ->
  FLU (y and z negated).  The primary is the IMU the primary EKF core runs on
  (``XKF4.PI``/``NKF4.PI`` with ``EK3_IMU_MASK``/``EK2_IMU_MASK``; the EKF is
  the one ``AHRS_EKF_TYPE`` selects), else instance 0 (ArduPilot's first IMU);
  one whose health flags (``GH``/``AH``) are mostly 0 gives way to the next.
* ``attitude`` <- the active EKF's quaternion of the primary core (``XKQ`` for
  EKF3, ``NKQ`` for EKF2; ``XKQ1``/``NKQ1`` per core in older logs), because
  it is the estimate ``ATT`` itself is computed from, at full precision
  (``ATT`` of old logs is in centidegrees) and without the Euler angles'
  singularity at +-90 deg pitch, which a tumbling throw passes through.
  Else ``ATT`` (Roll, Pitch, Yaw, ZYX Euler angles of FRD in NED), else
  ``AHR2`` (the backup DCM estimate: ``Q1..Q4`` where logged, else Euler).
  Both become ``Q_ENU_NED (x) q (x) Q_FRD_FLU``.
* ``altitude`` <- ``CTUN.Alt`` (the altitude controller's estimate above home)
  with ``z_dot = CTUN.CRt``; else ``BARO.Alt`` with ``BARO.CRt``; else the
  rangefinder ``RFND.Dist`` (``Dist1`` in old logs; readings whose status is
  not "good", or 0 in old logs, become NaN).
* ``controller`` <- ``RCOU``: motor commands ``u_1..u_n`` (see
  :mod:`flightlog.importers.ardupilot.common`).

Units come from the log's ``FMTU``/``UNIT``/``MULT`` records when it has them
(CTUN.CRt is ``cm/s`` through a 0.01 multiplier); logs from before FMTU
(ArduCopter 3.4 and older) use the units ArduPilot logged then (:data:`LEGACY`).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from flightlog.errors import MissingStreamError
from flightlog.importers.ardupilot.common import SI_UNITS, motor_outputs, normalised, pwm_range
from flightlog.importers.ardupilot.dataflash import DataFlash
from flightlog.importers.frames import (
    euler_to_quat,
    frd_to_flu,
    ned_frd_to_enu_flu,
    normalize_quats,
)

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
LEGACY = {  # (message, column) -> unit logged before FMTU (after the format character's scale)
    **{("IMU", c): "rad/s" for c in ("GyrX", "GyrY", "GyrZ")},
    **{("IMU", c): "m/s/s" for c in ("AccX", "AccY", "AccZ")},
    **{(m, c): "deg" for m in ("ATT", "AHR2") for c in ("Roll", "Pitch", "Yaw")},
    ("BARO", "Alt"): "m",
    ("BARO", "CRt"): "m/s",
    ("CTUN", "Alt"): "m",
    ("CTUN", "BarAlt"): "m",
    ("CTUN", "CRt"): "cm/s",
    ("RFND", "Dist"): "m",
    ("RFND", "Dist1"): "m",
}
RFND_GOOD = 4  # RangeFinder::Status::Good
SPEC = re.compile(r"^([A-Z][A-Z0-9_]*?)(?:\[(\d+)\])?(?:\.(\w+))?$")


@dataclass(frozen=True)
class Source:
    """One message, one instance of it (None: the message has no instance column)."""

    name: str
    instance: int | None = None

    @property
    def label(self) -> str:
        """``IMU[1]``, ``ATT``."""
        return self.name if self.instance is None else f"{self.name}[{self.instance}]"


@dataclass
class Picked:
    """A role's columns (SI, canonical frames), their boot times [us] and what was done."""

    source: str
    t_us: I64
    columns: dict[str, F64]
    conversions: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notes: dict[str, object] = field(default_factory=dict)


def parse_source(spec: str) -> tuple[Source, str]:
    """``NAME[INSTANCE][.FIELD]`` -> (source, field or "")."""
    m = SPEC.match(spec.strip())
    if m is None:
        raise ValueError(f"not a DataFlash source (NAME, NAME[INSTANCE] or NAME.FIELD): {spec!r}")
    inst = int(m.group(2)) if m.group(2) is not None else None
    return Source(m.group(1), inst), m.group(3) or ""


def instances(df: DataFlash, name: str) -> list[Source]:
    """Every instance of ``name`` in the log, in instance order."""
    if name not in df:
        return []
    col = df.formats[name].instance
    if col is None:
        return [Source(name)]
    return [Source(name, int(i)) for i in np.unique(df.columns(name)[col])]


def rows(df: DataFlash, src: Source) -> npt.NDArray[np.bool_]:
    """Which records of ``src.name`` belong to the instance."""
    fmt = df.formats[src.name]
    n = df.counts.get(src.name, 0)
    if src.instance is None or fmt.instance is None:
        return np.ones(n, dtype=bool)
    out: npt.NDArray[np.bool_] = df.columns(src.name)[fmt.instance] == src.instance
    return out


def si(
    df: DataFlash, src: Source, col: str, want: str, sel: npt.NDArray[np.bool_]
) -> tuple[F64, str]:
    """Column ``col`` in SI unit ``want``, and its unit as the log gives it."""
    fmt = df.formats[src.name]
    if col not in fmt.columns:
        raise MissingStreamError(df.path, src.label, f"{src.name} has no column {col}")
    values = df.column(src.name, col)[sel]  # in fmt.unit(col): MULT already applied
    unit = fmt.unit(col)
    if unit and fmt.scale(col) != 1.0:
        label = f"{unit} (raw x {fmt.scale(col):g})"
    elif unit:
        label = unit
    else:
        base = re.sub(r"\d+$", "", src.name)  # IMU2 -> IMU
        unit = LEGACY.get((base, col), want)
        label = unit
    dim, factor = SI_UNITS.get(unit, ("", 1.0))
    if dim != want:
        raise MissingStreamError(
            df.path, src.label, f"{src.name}.{col} is in {unit!r}, which is not a {want} unit"
        )
    return (values * factor if factor != 1.0 else values), label


def unit_note(df: DataFlash, src: Source) -> str:
    """Where the units came from: the log's FMTU records, or the legacy table."""
    fmt = df.formats[src.name]
    return "units from FMTU" if fmt.units is not None else "units assumed: the log has no FMTU"


def _group(cols: list[str], units: list[str]) -> str:
    """``GyrX..Z [rad/s]`` when the three share a unit, else each with its own."""
    if len(set(units)) == 1 and len(cols) == 3:
        return f"{cols[0]}..{cols[-1][-1]} [{units[0]}]"
    return ", ".join(f"{c} [{u}]" for c, u in zip(cols, units, strict=True))


def _clock(df: DataFlash, src: Source, sel: npt.NDArray[np.bool_]) -> I64:
    t: I64 = df.time_us(src.name)[sel]
    return t


def imu_sources(df: DataFlash) -> list[Source]:
    """Every IMU the log holds (``IMU[i]`` or ``IMU``, ``IMU2``, ``IMU3``)."""
    return [s for name in ("IMU", "IMU2", "IMU3") for s in instances(df, name)]


def _index_of(src: Source) -> int:
    if src.instance is not None:
        return src.instance
    tail = src.name[3:]
    return int(tail) - 1 if tail.isdigit() else 0


def primary_core(df: DataFlash, params: Mapping[str, float]) -> tuple[str, int | None]:
    """The active EKF (``"XK"`` EKF3, ``"NK"`` EKF2) and its primary core, if the log says."""
    ekf = {2: "NK", 3: "XK"}.get(int(params.get("AHRS_EKF_TYPE", 0)), "")
    if not ekf:
        ekf = "XK" if any(n.startswith("XK") for n in df.counts) else "NK"
    status = f"{ekf}F4"
    if status in df and "PI" in df.formats[status].columns:
        pi = np.asarray(df.columns(status)["PI"]).astype(np.int64)
        if len(pi):
            return ekf, int(np.bincount(pi - pi.min()).argmax() + pi.min())
    return ekf, None


def lane_switches(df: DataFlash, ekf: str) -> int:
    """How often the primary EKF core changes in the log (``XKF4.PI``/``NKF4.PI``)."""
    status = f"{ekf}F4"
    if status not in df or "PI" not in df.formats[status].columns:
        return 0
    pi = np.asarray(df.columns(status)["PI"]).astype(np.int64)
    return int(np.count_nonzero(np.diff(pi)))


def choose_imu(
    df: DataFlash, params: Mapping[str, float], cands: list[Source]
) -> tuple[Source, str]:
    """The primary IMU among ``cands`` and why (see the module docstring)."""
    ekf, core = primary_core(df, params)
    mask_name = {"XK": "EK3_IMU_MASK", "NK": "EK2_IMU_MASK"}[ekf]
    chosen, why = cands[0], "instance 0, ArduPilot's first IMU (the log names no primary)"
    if core is not None and mask_name in params:
        bits = [b for b in range(8) if int(params[mask_name]) >> b & 1]
        if core < len(bits):
            match = [c for c in cands if _index_of(c) == bits[core]]
            if match:
                chosen = match[0]
                n = 3 if ekf == "XK" else 2
                why = (
                    f"the primary EKF{n} core {core} runs on IMU {bits[core]} "
                    f"({ekf}F4.PI = {core}, {mask_name} = {int(params[mask_name])})"
                )
    for c in [chosen, *[x for x in cands if x != chosen]]:
        cols = df.columns(c.name)
        if "GH" not in cols or "AH" not in cols:
            return c, why
        sel = rows(df, c)
        healthy = np.mean((cols["GH"][sel] != 0) & (cols["AH"][sel] != 0)) if sel.any() else 0.0
        if healthy >= 0.5:
            return c, why
        why = f"{c.label} reports unhealthy gyro/accel (GH/AH = 0) in {1 - healthy:.0%} of samples"
    return chosen, why


def imu(df: DataFlash, src: Source) -> Picked:
    """The IMU stream from ``src`` (FRD -> FLU)."""
    sel = rows(df, src)
    parts: dict[str, F64] = {}
    notes = []
    for kind, want in (("Gyr", "rad/s"), ("Acc", "m/s/s")):
        names = [f"{kind}{a}" for a in "XYZ"]
        got = [si(df, src, c, want, sel) for c in names]
        parts[kind] = frd_to_flu(np.column_stack([v for v, _ in got]))
        notes.append(_group(names, [u for _, u in got]))
    cols = {f"acc_{k}": parts["Acc"][:, i] for i, k in enumerate("xyz")}
    cols.update({f"gyro_{k}": parts["Gyr"][:, i] for i, k in enumerate("xyz")})
    conv = (
        f"imu: {src.label} {', '.join(notes)} ({unit_note(df, src)}): body FRD -> FLU "
        "(y, z negated)"
    )
    return Picked(src.label, _clock(df, src, sel), cols, [conv])


def _quat_source(df: DataFlash, ekf: str, core: int | None) -> Source | None:
    name = f"{ekf}Q"
    for s in instances(df, name):
        if s.instance == (core or 0):
            return s
    per_core = f"{name}{(core or 0) + 1}"  # XKQ1 = core 0 in older logs
    return Source(per_core) if per_core in df else None


def attitude_sources(df: DataFlash, params: Mapping[str, float]) -> list[tuple[Source, str]]:
    """Attitude candidates in order of preference, with why each is preferred."""
    ekf, core = primary_core(df, params)
    out: list[tuple[Source, str]] = []
    q = _quat_source(df, ekf, core)
    n = f"EKF{3 if ekf == 'XK' else 2}"
    if q is not None:
        why = (
            f"the quaternion of the active {n}'s primary core {core or 0} (what ATT is "
            "computed from, without the Euler angles' singularity at +-90 deg pitch)"
        )
        out.append((q, why))
    if "ATT" in df:
        out.append((Source("ATT"), "ATT, the AHRS's Euler angles (no EKF quaternion in the log)"))
    if "AHR2" in df:
        out.append((Source("AHR2"), "AHR2, the backup DCM estimate (no EKF quaternion, no ATT)"))
    return out


def attitude(df: DataFlash, src: Source) -> Picked:
    """The attitude stream from a quaternion (``Q1..Q4``) or Euler (``Roll, Pitch, Yaw``) source."""
    sel = rows(df, src)
    cols = df.formats[src.name].columns
    warn: list[str] = []
    if all(f"Q{i}" in cols for i in range(1, 5)):
        raw = np.column_stack([df.column(src.name, f"Q{i}")[sel] for i in range(1, 5)])
        keep = np.linalg.norm(raw, axis=1) > 0.5  # AHR2 logs zeros before it has a solution
        if not keep.all():
            warn.append(
                f"attitude: {np.count_nonzero(~keep)} {src.label} sample(s) with |q| ~ 0 dropped"
            )
        sel = np.flatnonzero(sel)[keep]
        q, off = normalize_quats(raw[keep])
        if off:
            warn.append(
                f"attitude: {off} {src.label} quaternion(s) off unit norm by > 1e-3, normalised"
            )
        how = f"{src.label} Q1..Q4 (wxyz, NED <- FRD)"
        mask = np.zeros(len(rows(df, src)), dtype=bool)
        mask[sel] = True
        t = _clock(df, src, mask)
    else:
        names = ["Yaw", "Pitch", "Roll"]
        got = [si(df, src, c, "rad", sel) for c in names]
        q = euler_to_quat(np.column_stack([v for v, _ in got]), "ZYX")
        units = {u for _, u in got}
        unit = units.pop() if len(units) == 1 else "/".join(u for _, u in got)
        how = (
            f"{src.label} Yaw, Pitch, Roll [{unit}] ({unit_note(df, src)}), ZYX Euler angles "
            "of FRD in NED -> quaternion"
        )
        t = _clock(df, src, sel)
    q = ned_frd_to_enu_flu(q)
    conv = f"attitude: {how} -> ENU <- FLU as Q_ENU_NED (x) q (x) Q_FRD_FLU"
    return Picked(src.label, t, {f"q_{k}": q[:, i] for i, k in enumerate("wxyz")}, [conv], warn)


def altitude_sources(df: DataFlash) -> list[tuple[Source, str]]:
    """Altitude candidates (source with field) in order of preference."""
    out = []
    if "CTUN" in df and "Alt" in df.formats["CTUN"].columns:
        out.append((Source("CTUN"), "Alt"))
    out += [(s, "Alt") for s in instances(df, "BARO")[:1]]
    for s in instances(df, "RFND")[:1]:
        out.append((s, "Dist" if "Dist" in df.formats["RFND"].columns else "Dist1"))
    return out


def altitude(df: DataFlash, src: Source, fld: str) -> Picked:
    """``z`` (and ``z_dot`` where the message has a climb rate) from ``src.fld``."""
    sel = rows(df, src)
    z, unit = si(df, src, fld, "m", sel)
    cols = {"z": z}
    what = f"altitude: z = {src.label}.{fld} [{unit}]"
    warn: list[str] = []
    if src.name == "RFND":
        status = df.columns("RFND").get("Stat")
        bad = (np.asarray(status)[sel] != RFND_GOOD) if status is not None else (z <= 0)
        if bad.any():
            z = z.copy()
            z[bad] = math.nan
            cols["z"] = z
            warn.append(
                f"altitude: {np.count_nonzero(bad)} {src.label} reading(s) not good "
                f"({'Stat != 4' if status is not None else 'distance 0'}) set to NaN"
            )
    elif "CRt" in df.formats[src.name].columns and fld in ("Alt", "BarAlt", "BAlt"):
        rate, runit = si(df, src, "CRt", "m/s", sel)
        cols["z_dot"] = rate
        what += f", z_dot = {src.label}.CRt [{runit}]"
    what += f" ({unit_note(df, src)})"
    return Picked(f"{src.label}.{fld}", _clock(df, src, sel), cols, [what], warn)


def controller(df: DataFlash, params: Mapping[str, float], motors: int | None) -> Picked | None:
    """Motor commands from ``RCOU``, or None when the log cannot say which outputs are motors."""
    if "RCOU" not in df:
        return None
    cols = df.formats["RCOU"].columns
    chans = [c for c in cols if re.fullmatch(r"Ch?\d+", c)]
    mapping, how = motor_outputs(params, len(chans), motors)
    if not mapping:
        return None
    lo, hi, rng = pwm_range(params)
    by_number = {int(re.sub(r"\D", "", c)): c for c in chans}
    out = {
        f"u_{m}": normalised(df.column("RCOU", by_number[o]), lo, hi)
        for m, o in mapping.items()
        if o in by_number
    }
    outputs = ", ".join(f"u_{m} <- {by_number[o]}" for m, o in mapping.items() if o in by_number)
    conv = (
        f"controller: RCOU PWM [us] -> u_i = (pwm - {lo:g}) / ({hi:g} - {lo:g}) ({rng}); "
        f"{outputs} ({how}); a 0 pulse -> NaN"
    )
    return Picked("RCOU", df.time_us("RCOU"), out, [conv])
