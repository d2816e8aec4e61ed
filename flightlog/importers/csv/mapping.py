"""CSV files in any layout, read through a TOML column/unit map.

``flightlog info IMU.csv --mapping my.toml`` reads ``IMU.csv`` (and any other
file the map names) into canonical streams.  A map has one table per stream
role (``imu`` required; ``attitude``, ``altitude``, ``pilot`` optional) and an
optional ``[time]`` table of defaults::

    [time]                       # defaults for every stream's time column
    column = "time"
    unit = "s"                   # s | ms | us | ns
    offset = 0.0                 # [s] added after the unit conversion
    absolute = false             # true: times since the Unix epoch (sets the start time)
    duplicates = "error"         # repeated timestamps: error | keep-first | keep-last

    [imu]                        # file: default the CSV given on the command line
    frame = "FLU"                # body axes of the columns: FLU, or FRD (y, z negated)
    acc = { columns = ["ax", "ay", "az"], unit = "g" }         # m/s^2 | g | mg
    gyro = { columns = ["wx", "-wy", "wz"], unit = "deg/s" }   # rad/s | deg/s

    [attitude]
    frame = "NED"                # ENU (world ENU, body FLU) or NED (world NED, body FRD)
    quaternion = { columns = ["qx", "qy", "qz", "qw"], order = "xyzw" }   # or "wxyz"
    # euler = { columns = ["yaw", "pitch", "roll"], sequence = "ZYX", unit = "deg" }

    [altitude]
    file = "{log_dir}/baro.csv"  # relative to the map file; {log_dir} = the CSV's folder
    time = { column = "stamp", unit = "ms", offset = -0.25 }
    z = { column = "Down", unit = "m" }          # m | cm | mm | ft
    z_dot = { column = "vd", unit = "m/s" }      # m/s | cm/s | mm/s | ft/s
    frame = "NED"                # z is then a down coordinate and is negated

    [pilot]
    quaternion = { columns = ["rw", "rx", "ry", "rz"] }
    z_usr = { column = "z_ref", unit = "m" }

Rules.  Column names are matched after stripping blanks; a leading ``-``
negates a column (unless a column has that literal name), and the order of
``columns`` is the axis order, so sign and axis remaps are written in place.
``columns`` of a quaternion follow ``order``; Euler angles follow ``sequence``
(scipy's convention: upper case intrinsic, ``"ZYX"`` = yaw, pitch, roll).
``g`` is standard gravity, 9.80665 m/s^2.  Each stream keeps its own rate;
files share one time base (plus their ``offset``) and alignment onto the
controller clock happens later, causally.  Rows with a NaN in a used column
are dropped with a warning counting them; a decreasing timestamp, a duplicate
one (unless ``duplicates`` says otherwise), a missing column or file, an
unknown map key or unit is a :class:`~flightlog.errors.LogFormatError` naming
the file, row, column or key.  Every conversion is recorded in
``metadata.conversions``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pandas as pd

from flightlog.errors import LogFormatError
from flightlog.fileio import check_input, read_text
from flightlog.importers import ImportOptions
from flightlog.importers.csv import read_csv
from flightlog.importers.frames import (
    FRAMES,
    euler_to_quat,
    frd_to_flu,
    ned_frd_to_enu_flu,
    normalize_quats,
)
from flightlog.log.types import FlightLog, LogMetadata

FloatArray = npt.NDArray[np.float64]
STANDARD_GRAVITY = 9.80665

UNITS: dict[str, dict[str, float]] = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9},
    "acc": {"m/s^2": 1.0, "m/s2": 1.0, "g": STANDARD_GRAVITY, "mg": STANDARD_GRAVITY / 1e3},
    "gyro": {"rad/s": 1.0, "deg/s": math.pi / 180.0},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "ft": 0.3048},
    "speed": {"m/s": 1.0, "cm/s": 1e-2, "mm/s": 1e-3, "ft/s": 0.3048},
}
TIME_KEYS = {"column", "unit", "offset", "absolute", "duplicates"}
STREAM_KEYS = {
    "imu": {"file", "delimiter", "time", "frame", "acc", "gyro"},
    "attitude": {"file", "delimiter", "time", "frame", "quaternion", "euler"},
    "altitude": {"file", "delimiter", "time", "frame", "z", "z_dot"},
    "pilot": {"file", "delimiter", "time", "frame", "quaternion", "euler", "z_usr"},
}
FIELD_KEYS = {
    "vector": {"columns", "unit"},
    "quaternion": {"columns", "order"},
    "euler": {"columns", "sequence", "unit"},
    "scalar": {"column", "unit"},
}


class _Map:
    """The parsed TOML with key checking; errors name the map file and the key."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.doc = tomllib.loads(read_text(path, "--mapping file"))
        except tomllib.TOMLDecodeError as err:
            raise LogFormatError(path, f"not a valid TOML map: {err}") from err
        self.check(self.doc, "", {"version", "description", "time", *STREAM_KEYS})
        if "imu" not in self.doc:
            raise LogFormatError(path, "the map has no [imu] table (acc and gyro are required)")

    def fail(self, reason: str) -> LogFormatError:
        return LogFormatError(self.path, reason)

    def check(self, table: Any, where: str, known: set[str]) -> Mapping[str, Any]:
        if not isinstance(table, Mapping):
            raise self.fail(f"{where or 'the map'} must be a table")
        for key in table:
            if key not in known:
                raise self.fail(
                    f"unknown key {(where + '.' if where else '') + key!r} "
                    f"(known: {', '.join(sorted(known))})"
                )
        return table

    def unit(self, kind: str, value: Any, where: str, default: str) -> tuple[float, str]:
        name = default if value is None else str(value)
        if name not in UNITS[kind]:
            raise self.fail(f"{where}: unknown unit {name!r} (known: {', '.join(UNITS[kind])})")
        return UNITS[kind][name], name

    def number(self, value: Any, where: str) -> float:
        """A finite number from the map (TOML int or float; not a string, not a boolean)."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.fail(f"{where} must be a number of seconds, got {value!r}")
        if not math.isfinite(value):
            raise self.fail(f"{where} must be finite, got {value!r}")
        return float(value)

    def delimiter(self, value: Any, where: str) -> str:
        """One character that separates fields: pandas reads longer ones as regular expressions."""
        if not isinstance(value, str) or len(value) != 1 or value in '"\r\n':
            raise self.fail(
                f'{where} must be one character such as ",", ";" or "\\t" '
                f"(not a quote or a line break), got {value!r}"
            )
        return value


class _Reader:
    """Reads the files a map names (each once) and builds the streams."""

    def __init__(self, csv_path: Path, spec: _Map, log: FlightLog) -> None:
        self.csv_path = csv_path
        self.map = spec
        self.log = log
        self.frames: dict[tuple[Path, str], pd.DataFrame] = {}
        self.used: list[str] = []
        self.absolute: dict[str, bool] = {}

    def file_of(self, table: Mapping[str, Any]) -> Path:
        if "file" not in table:
            return self.csv_path
        text = str(table["file"]).replace("{log_dir}", str(self.csv_path.resolve().parent))
        p = Path(text)
        return p if p.is_absolute() else self.map.path.parent / p

    def table(self, path: Path, delimiter: str) -> pd.DataFrame:
        key = (path.resolve(), delimiter)
        if key not in self.frames:
            if not path.exists():
                raise LogFormatError(path, "file named in the map not found")
            check_input(path, "file named by the map")
            try:
                df = read_csv(path, sep=delimiter)
            except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as err:
                raise LogFormatError(path, f"not a readable CSV: {err}") from err
            df.columns = [str(c).strip() for c in df.columns]
            self.frames[key] = df
        return self.frames[key]

    def column(self, path: Path, df: pd.DataFrame, name: str, where: str) -> FloatArray:
        name = str(name).strip()
        sign = 1.0
        if name not in df.columns and name.startswith("-"):
            name, sign = name[1:].strip(), -1.0
        if name not in df.columns:
            raise LogFormatError(
                path, f"missing column {name!r} for {where} (columns: {', '.join(df.columns)})"
            )
        values = _numeric(path, df, name).astype(np.float64)
        self.used.append(("-" if sign < 0 else "") + name)
        if sign < 0:
            self.log.metadata.conversions.append(f"{where}: column {name!r} negated (map sign)")
        return sign * values


def _numeric(path: Path, df: pd.DataFrame, name: str) -> npt.NDArray[Any]:
    """Column ``name`` as numbers (integers stay integers); text is an error naming the row."""
    values = pd.to_numeric(df[name], errors="coerce").to_numpy()
    bad = np.isnan(values.astype(np.float64)) & df[name].notna().to_numpy()
    if bad.any():
        row = int(np.flatnonzero(bad)[0]) + 1
        raise LogFormatError(path, f"column {name!r}: non-numeric value at data row {row}")
    return values


def _times(
    reader: _Reader, path: Path, df: pd.DataFrame, role: str, spec: Mapping[str, Any]
) -> tuple[FloatArray, int]:
    """Times [s, relative to their first value] and the first value [ns]."""
    m = reader.map
    tcfg = {**m.check(m.doc.get("time", {}), "time", TIME_KEYS)}
    tcfg.update(m.check(spec.get("time", {}), f"{role}.time", TIME_KEYS))
    scale, unit = m.unit("time", tcfg.get("unit"), f"{role}.time", "s")
    name = str(tcfg.get("column", "t")).strip()
    if name not in df.columns:
        raise LogFormatError(
            path, f"missing time column {name!r} for {role} (columns: {', '.join(df.columns)})"
        )
    raw = _numeric(path, df, name)
    first = raw[np.flatnonzero(~np.isnan(raw.astype(np.float64)))[:1]]
    first_val = first[0] if len(first) else 0
    if np.issubdtype(raw.dtype, np.integer):  # keep every digit of integer epoch stamps
        rel = (raw - first_val).astype(np.float64) * scale
    else:
        rel = (raw.astype(np.float64) - float(first_val)) * scale
    where = f"{role}.time.offset" if "offset" in spec.get("time", {}) else "time.offset"
    offset = m.number(tcfg.get("offset", 0.0), where)
    if np.issubdtype(raw.dtype, np.integer):
        first_ns = int(first_val) * round(scale * 1e9)  # exact: 1 ns .. 1 s per unit
    else:
        first_ns = round(float(first_val) * scale * 1e9)
    reader.absolute[role] = bool(tcfg.get("absolute", False))
    if unit != "s" or offset:
        note = f"{role}: time column {name!r} [{unit}] -> s"
        reader.log.metadata.conversions.append(note + (f", offset {offset:+g} s" if offset else ""))
    if path != reader.csv_path:
        reader.log.metadata.conversions.append(
            f"{role}: from {path.name}, on the time base of {reader.csv_path.name} "
            f"(offset {offset:+g} s), merged by time"
        )
    return rel + offset, first_ns


def _check_order(
    path: Path, t: FloatArray, rows: npt.NDArray[np.int64], policy: str, log: FlightLog, role: str
) -> npt.NDArray[np.bool_]:
    """Rows to keep under the duplicate policy; raises at a decreasing (or refused repeated) t."""
    steps = np.diff(t)
    dec = np.flatnonzero(steps < 0)
    if len(dec):
        i = dec[0] + 1
        raise LogFormatError(
            path, f"{role}: decreasing timestamp at data row {rows[i] + 1} ({t[i]!r} s)"
        )
    dup = np.flatnonzero(steps == 0)
    keep = np.ones(len(t), dtype=bool)
    if len(dup) == 0:
        return keep
    if policy == "error":
        i = dup[0] + 1
        raise LogFormatError(
            path,
            f"{role}: duplicate timestamp at data row {rows[i] + 1} ({t[i]!r} s; set "
            'time.duplicates = "keep-first" or "keep-last" in the map to accept it)',
        )
    keep[dup + 1 if policy == "keep-first" else dup] = False
    log.warn(
        f"{role}: {len(dup)} duplicate timestamp(s) in {path.name}, {policy} "
        f"(first at data row {rows[dup[0] + 1] + 1})"
    )
    return keep


def _vector(
    reader: _Reader, path: Path, df: pd.DataFrame, role: str, name: str, field: Any, kind: str
) -> FloatArray:
    where = f"{role}.{name}"
    f = reader.map.check(field, where, FIELD_KEYS["vector"])
    cols = f.get("columns")
    if not isinstance(cols, list) or len(cols) != 3:
        raise reader.map.fail(f"{where}.columns must list 3 column names (x, y, z)")
    default = {"acc": "m/s^2", "gyro": "rad/s"}[kind]
    scale, unit = reader.map.unit(kind, f.get("unit"), where, default)
    if scale != 1.0:
        reader.log.metadata.conversions.append(f"{where}: {unit} -> {default} (x {scale:.6g})")
    return np.column_stack([reader.column(path, df, c, where) for c in cols]) * scale


def _rotation(
    reader: _Reader,
    path: Path,
    df: pd.DataFrame,
    role: str,
    spec: Mapping[str, Any],
    world_ned: bool,
) -> FloatArray:
    m = reader.map
    if ("quaternion" in spec) == ("euler" in spec):
        raise m.fail(f"[{role}] needs exactly one of quaternion or euler")
    log = reader.log
    if "quaternion" in spec:
        f = m.check(spec["quaternion"], f"{role}.quaternion", FIELD_KEYS["quaternion"])
        order = str(f.get("order", "wxyz"))
        cols = f.get("columns")
        if order not in ("wxyz", "xyzw") or not isinstance(cols, list) or len(cols) != 4:
            raise m.fail(f"{role}.quaternion: order must be wxyz or xyzw, with 4 columns")
        q = np.column_stack([reader.column(path, df, c, f"{role}.quaternion") for c in cols])
        if order == "xyzw":
            q = q[:, [3, 0, 1, 2]]
            log.metadata.conversions.append(f"{role}: quaternion xyzw -> wxyz")
    else:
        f = m.check(spec["euler"], f"{role}.euler", FIELD_KEYS["euler"])
        cols, seq = f.get("columns"), str(f.get("sequence", "ZYX"))
        if not isinstance(cols, list) or len(cols) != 3:
            raise m.fail(f"{role}.euler.columns must list 3 angles in the order of the sequence")
        scale, unit = m.unit("angle", f.get("unit"), f"{role}.euler", "rad")
        ang = np.column_stack([reader.column(path, df, c, f"{role}.euler") for c in cols]) * scale
        try:
            q = euler_to_quat(ang, seq)
        except ValueError as err:
            raise m.fail(f"{role}.euler.sequence: {err}") from err
        log.metadata.conversions.append(
            f"{role}: Euler {seq} ({', '.join(map(str, cols))}) [{unit}] -> quaternion"
        )
    if world_ned:
        q = ned_frd_to_enu_flu(q)
        log.metadata.conversions.append(f"{role}: NED <- FRD -> ENU <- FLU")
    return q


def _stream(reader: _Reader, role: str, spec: Mapping[str, Any]) -> tuple[pd.DataFrame, int]:
    m = reader.map
    spec = m.check(spec, role, STREAM_KEYS[role])
    path = reader.file_of(spec)
    df = reader.table(path, m.delimiter(spec.get("delimiter", ","), f"{role}.delimiter"))
    frame = str(spec.get("frame", "ENU")).upper()
    if frame not in FRAMES:
        raise m.fail(f"{role}.frame: unknown frame {frame!r} (ENU, FLU, NED or FRD)")
    ned = FRAMES[frame] == "NED"
    cols: dict[str, FloatArray] = {}
    reader.used = []
    if role == "imu":
        for name in ("acc", "gyro"):
            if name not in spec:
                raise m.fail(f"[imu] needs {name} = {{ columns = [...], unit = ... }}")
            v = _vector(reader, path, df, role, name, spec[name], name)
            v = frd_to_flu(v) if ned else v
            cols.update({f"{name}_{a}": v[:, k] for k, a in enumerate("xyz")})
        if ned:
            reader.log.metadata.conversions.append("imu: body FRD -> FLU (y, z negated)")
    if role in ("attitude", "pilot") and (
        "quaternion" in spec or "euler" in spec or role == "attitude"
    ):
        q = _rotation(reader, path, df, role, spec, ned)
        prefix = "q_" if role == "attitude" else "q_usr_"
        cols.update({f"{prefix}{a}": q[:, k] for k, a in enumerate("wxyz")})
    for name, kind in (("z", "length"), ("z_dot", "speed"), ("z_usr", "length")):
        if name not in spec or name not in STREAM_KEYS[role]:
            continue
        f = m.check(spec[name], f"{role}.{name}", FIELD_KEYS["scalar"])
        scale, unit = m.unit(
            kind, f.get("unit"), f"{role}.{name}", "m" if kind == "length" else "m/s"
        )
        cols[name] = reader.column(path, df, f.get("column", ""), f"{role}.{name}") * scale
        if ned:
            cols[name] = -cols[name]
        if scale != 1.0 or ned:
            sign = "-" if ned else ""
            reader.log.metadata.conversions.append(f"{role}.{name}: {sign}value [{unit}] -> SI")
    if role == "altitude" and "z" not in cols:
        raise m.fail("[altitude] needs z = { column = ..., unit = ... }")
    if not cols:
        raise m.fail(f"[{role}] maps no columns")
    t, first_ns = _times(reader, path, df, role, spec)
    out = pd.DataFrame({"t": t, **cols})
    out = _clean(reader, path, role, spec, out)
    reader.log.metadata.topic_map[role] = f"{path.name}: {', '.join(reader.used)}"
    reader.log.metadata.extra.setdefault("files", {})[role] = str(path)
    return out, first_ns


def _clean(
    reader: _Reader, path: Path, role: str, spec: Mapping[str, Any], out: pd.DataFrame
) -> pd.DataFrame:
    bad = out.isna().any(axis=1).to_numpy()
    if bad.all():
        raise LogFormatError(path, f"{role}: no row without NaN in the mapped columns")
    if bad.any():
        rows = np.flatnonzero(bad)
        reader.log.warn(
            f"{role}: {len(rows)} row(s) of {path.name} with NaN in mapped columns dropped "
            f"(first at data row {int(rows[0]) + 1})"
        )
    rows_kept = np.flatnonzero(~bad)
    out = out[~bad].reset_index(drop=True)
    tcfg = {**reader.map.doc.get("time", {}), **spec.get("time", {})}
    policy = str(tcfg.get("duplicates", "error"))
    if policy not in ("error", "keep-first", "keep-last"):
        raise reader.map.fail(f"{role}.time.duplicates must be error, keep-first or keep-last")
    keep = _check_order(path, out["t"].to_numpy(), rows_kept, policy, reader.log, role)
    if "q_w" in out or "q_usr_w" in out:
        p = "q_" if "q_w" in out else "q_usr_"
        q, off = normalize_quats(out[[f"{p}{a}" for a in "wxyz"]].to_numpy())
        if off:
            reader.log.warn(
                f"{role}: {off} quaternion(s) with |q| off 1 by more than 1e-3 (normalised)"
            )
        out[[f"{p}{a}" for a in "wxyz"]] = q
    return out[keep].reset_index(drop=True)


def named_files(path: Path, mapping: Path) -> list[Path]:
    """Every file the map ``mapping`` reads for the CSV ``path`` (``path`` itself included)."""
    spec = _Map(Path(mapping))
    reader = _Reader(Path(path), spec, FlightLog(metadata=LogMetadata(source=str(path))))
    files = {reader.file_of(spec.doc[role]) for role in STREAM_KEYS if role in spec.doc}
    return sorted(files | {Path(path)})


def read_mapped_csv(path: Path, options: ImportOptions) -> FlightLog:
    """Read ``path`` (and the files its map names) through the TOML map ``options.mapping``."""
    assert options.mapping is not None
    spec = _Map(Path(options.mapping))
    log = FlightLog(metadata=LogMetadata(source=str(path), format="csv", time_source="log"))
    log.metadata.extra["map"] = str(options.mapping)
    reader = _Reader(Path(path), spec, log)
    firsts: dict[str, int] = {}
    for role in ("imu", "attitude", "altitude", "pilot"):
        if role in spec.doc:
            log.streams[role], firsts[role] = _stream(reader, role, spec.doc[role])
    base = min(firsts.values())  # one time base for every file
    for role, first in firsts.items():
        log.streams[role]["t"] += (first - base) * 1e-9
    absolute = all(reader.absolute.values())
    log.metadata.start_ns = base if absolute else 0
    log.rebase_time()
    if not absolute:
        log.metadata.start_ns = 0  # relative times: the absolute start is unknown
    log.metadata.extra["time_base"] = "Unix epoch" if absolute else "relative (start unknown)"
    _report_overlap(log)
    return log


def _report_overlap(log: FlightLog) -> None:
    imu = log["imu"]["t"]
    lo, hi = float(imu.iloc[0]), float(imu.iloc[-1])
    for role, df in log.streams.items():
        if role == "imu" or not len(df):
            continue
        a, b = float(df["t"].iloc[0]), float(df["t"].iloc[-1])
        if b < lo or a > hi:
            log.warn(
                f"{role} covers {a:.3f}-{b:.3f} s but the imu {lo:.3f}-{hi:.3f} s: no overlap; "
                "check the time offsets in the map"
            )
