"""The DataFlash record reader against pymavlink's own reader, on every real log and made ones.

pymavlink's ``DFReader`` is the reference: the counts of every message type,
every record's time and every decoded value must be what its ``recv_msg()``
loop yields.  Text logs are made from the real ``.bin`` files in ``tmp_path``
(:mod:`tests.flightlog.dataflash_text`) and compared with ``DFReader_text``.
"""

from __future__ import annotations

import struct
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flightlog.importers.ardupilot.importer import open_dataflash
from tests.flightlog.dataflash_synth import Writer, throw_log
from tests.flightlog.dataflash_text import bin_to_text

BINS = (
    "dronekit-la-testdata_log171.bin",
    "ADGFuzz_sitl_copter_00000001.BIN",
    "diaven-LogAnalyzer_sample01.bin",
)
USED = ("IMU", "IMU2", "IMU3", "ATT", "XKQ", "AHR2", "BARO", "CTUN", "RFND", "RCOU",
        "MODE", "MSG", "PARM", "GPS", "EV", "FMTU", "UNIT", "MULT")  # fmt: skip


def pymavlink_read(path: Path, text: bool = False) -> dict[str, Any]:
    """Every message through pymavlink: counts, boot times and values per type."""
    from pymavlink import DFReader

    reader = DFReader.DFReader_text(str(path)) if text else DFReader.DFReader_binary(str(path))
    counts: Counter[str] = Counter()
    times: dict[str, list[float]] = defaultdict(list)
    values: dict[str, list[dict[str, Any]]] = defaultdict(list)
    while (m := reader.recv_msg()) is not None:
        kind = m.get_type()
        counts[kind] += 1
        times[kind].append(m._timestamp)
        if kind in USED:
            values[kind].append({c: getattr(m, c) for c in m.get_fieldnames()})
    base = reader.clock.timebase if reader.clock is not None else 0.0
    reader.close()
    return {"counts": counts, "times": times, "values": values, "base": base}


@pytest.fixture(scope="module", params=BINS)
def real_bin(request: pytest.FixtureRequest, real_logs: Path) -> tuple[Path, dict[str, Any]]:
    path = real_logs / "ardupilot" / request.param
    return path, pymavlink_read(path)


def test_counts_equal_pymavlink_for_every_type(real_bin: tuple[Path, dict[str, Any]]) -> None:
    path, ref = real_bin
    df = open_dataflash(path)
    assert df.counts == dict(ref["counts"])


def test_times_equal_pymavlink_for_every_type(real_bin: tuple[Path, dict[str, Any]]) -> None:
    path, ref = real_bin
    df = open_dataflash(path)
    for kind, stamps in ref["times"].items():
        boot = np.asarray(stamps) - ref["base"]  # pymavlink adds a GPS time base
        np.testing.assert_allclose(df.time_us(kind) * 1e-6, boot, rtol=0, atol=1e-6, err_msg=kind)


def test_values_equal_pymavlink(real_bin: tuple[Path, dict[str, Any]]) -> None:
    path, ref = real_bin
    df = open_dataflash(path)
    for kind, recs in ref["values"].items():
        cols = df.columns(kind)
        for col in recs[0]:
            want = [r[col] for r in recs]
            got = cols[col]
            if isinstance(want[0], str):
                assert list(got) == want, (kind, col)
            else:  # exactly: the same multipliers, the same division
                np.testing.assert_array_equal(
                    np.asarray(got, np.float64), want, err_msg=f"{kind}.{col}"
                )


def test_units_and_instances_are_the_logs_own(real_logs: Path) -> None:
    from pymavlink import DFReader

    path = real_logs / "ardupilot" / "ADGFuzz_sitl_copter_00000001.BIN"
    ref = DFReader.DFReader_binary(str(path))
    df = open_dataflash(path)
    for name in ("IMU", "CTUN", "BARO", "RFND", "ATT"):
        if name not in df:
            continue
        theirs = next(f for f in ref.formats.values() if f.name == name)
        ours = df.formats[name]
        assert ours.instance == theirs.instance_field, name
        for col in ours.columns:  # pymavlink shows MULT as a prefix: "cm/s" = m/s x 0.01
            unit, scale = ours.unit(col), ours.scale(col)
            if unit and scale != 1.0:
                prefix = DFReader.MULT_TO_PREFIX.get(scale)
                unit = prefix + unit if prefix is not None else f"{scale:.4g} {unit}"
            assert unit == theirs.get_unit(col), (name, col)
    ref.close()


@pytest.mark.parametrize("name", BINS)
def test_text_log_reads_as_pymavlink_reads_it(tmp_path: Path, real_logs: Path, name: str) -> None:
    src = real_logs / "ardupilot" / name
    txt = bin_to_text(src, tmp_path / "log.log")
    ref = pymavlink_read(tmp_path / "log.log", text=True)
    df = open_dataflash(tmp_path / "log.log")
    assert type(df).__name__ == "TextDataFlash"
    assert df.counts == dict(ref["counts"])
    binary = open_dataflash(src)
    for kind in ("IMU", "ATT", "XKQ", "CTUN", "BARO", "RCOU", "MODE", "MSG", "PARM"):
        if kind not in binary or txt.get(kind, 0) != binary.counts[kind]:
            continue
        np.testing.assert_array_equal(df.time_us(kind), binary.time_us(kind), err_msg=kind)
        for col, values in binary.columns(kind).items():
            if values.dtype == object:
                assert list(df.columns(kind)[col]) == list(values), (kind, col)
            else:
                np.testing.assert_array_equal(
                    np.asarray(df.columns(kind)[col], np.float64),
                    np.asarray(values, np.float64),
                    err_msg=f"{kind}.{col}",
                )


def _made(tmp_path: Path, write: Any) -> tuple[Path, dict[str, Any]]:
    w = Writer()
    w.define(129, "MSG", "QZ", "TimeUS,Message")
    w.define(130, "IMU", "QffffffIIf", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T")
    write(w)
    path = w.save(tmp_path / "made.bin")
    return path, pymavlink_read(path)


def _imu(w: Writer, t: int) -> None:
    w.add("IMU", t, 0.1, 0.2, 0.3, 0.0, 0.0, -9.81, 0, 0, 25.0)


@pytest.mark.parametrize(
    "case",
    ["junk between records", "cut last record", "type defined after use", "unpackable format"],
)
def test_damaged_logs_read_as_pymavlink_reads_them(tmp_path: Path, case: str) -> None:
    def write(w: Writer) -> None:
        w.add("MSG", 1, "ArduCopter V4.5.0")
        for i in range(20):
            _imu(w, 1000 * i)
            if case == "junk between records" and i in (3, 9):
                w.raw(b"\x00\xa3\x17\xa3\x95\xee" * 5)  # a false header of an undefined type
        if case == "type defined after use":
            w.raw(b"\xa3\x95\x90" + struct.pack("<Qf", 99, 1.5))
            w.define(0x90, "LATE", "Qf", "TimeUS,V")
        if case == "unpackable format":
            w.define(0x91, "BADF", "Qf", "TimeUS,V,W")
            w.out[-89 + 4] = 20  # Length 20, but "Qf" is 12 bytes + 3
            w.raw(b"\xa3\x95\x91" + bytes(17))
            _imu(w, 99_000)
        if case == "cut last record":
            w.raw(b"\xa3\x95\x82" + bytes(10))

    path, ref = _made(tmp_path, write)
    df = open_dataflash(path)
    assert df.counts == dict(ref["counts"])
    np.testing.assert_allclose(
        df.time_us("IMU") * 1e-6, np.asarray(ref["times"]["IMU"]) - ref["base"], atol=1e-9
    )
    if case == "junk between records":
        assert any("skipped" in w for w in df.warnings)
    if case == "cut last record":
        assert any("truncated" in w for w in df.warnings)


def test_made_throw_log_reads_as_pymavlink_reads_it(tmp_path: Path) -> None:
    path = throw_log(tmp_path / "throw.bin")
    ref = pymavlink_read(path)
    df = open_dataflash(path)
    assert df.counts == dict(ref["counts"])
    assert df.formats["IMU"].instance == "I"
    assert df.formats["IMU"].unit("GyrX") == "deg/s"
    assert df.formats["CTUN"].unit("CRt") == "m/s" and df.formats["CTUN"].scale("CRt") == 0.01
