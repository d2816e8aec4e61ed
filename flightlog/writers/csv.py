"""Canonical CSV writer (SPEC section 4): one wide table ticked on the IMU samples.

Each row is an IMU sample; the other streams contribute their latest value at
or before that row's time (causal, ``merge_asof`` backward), NaN before their
first sample.  Columns: ``t, acc_*, gyro_*`` then whichever of ``q_*``, ``z``,
``z_dot``, ``q_usr_*``, ``z_usr`` the log has, then the ``controller`` stream's
columns (Trace columns, motor commands ``u_i``; those whose names would collide
with the canonical ones are left out, with a warning).  The table has no place
for the absolute start time, for a ``truth`` stream, for other columns of a
stream or for the source's other topics: all are listed in one warning.  Floats
are written in their shortest round-trip form, so IMU values read back bit for bit.
A simulated log's provenance goes into a sidecar ``NAME.csv.json``
(:mod:`flightlog.log.provenance`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from flightlog.errors import OutputError
from flightlog.fileio import atomic_path, ensure_not_input
from flightlog.log import provenance
from flightlog.log.types import FlightLog
from flightlog.writers._carry import describe_topics, not_carried, other_topics

IMU = ["t", "acc_x", "acc_y", "acc_z", "gyro_x", "gyro_y", "gyro_z"]
GROUPS = {
    "attitude": ["q_w", "q_x", "q_y", "q_z"],
    "altitude": ["z", "z_dot"],
    "pilot": ["q_usr_w", "q_usr_x", "q_usr_y", "q_usr_z", "z_usr"],
}


def wide_table(log: FlightLog) -> tuple[pd.DataFrame, list[str]]:
    """The canonical wide table of ``log`` and notes about what it could not hold."""
    if "imu" not in log:
        raise OutputError(log.metadata.source or "log", "a canonical CSV needs an imu stream")
    notes: list[str] = []
    table = (
        log["imu"][IMU].sort_values("t", kind="stable").reset_index(drop=True).astype(np.float64)
    )
    extra = [c for c in log["imu"].columns if c not in IMU]
    if extra:
        notes.append(f"imu column(s) {', '.join(extra)} (no canonical column)")
    for role, cols in GROUPS.items():
        if role not in log:
            continue
        have = [c for c in cols if c in log[role].columns]
        extra = [c for c in log[role].columns if c != "t" and c not in cols]
        if extra:
            notes.append(f"{role} column(s) {', '.join(extra)} (no canonical column)")
        src = log[role][["t", *have]].sort_values("t", kind="stable").astype(np.float64)
        table = pd.merge_asof(table, src, on="t", direction="backward")
    if "controller" in log:
        ctl = log["controller"]
        clash = [c for c in ctl.columns if c != "t" and c in table.columns]
        keep = [c for c in ctl.columns if c != "t" and c not in table.columns]
        if clash:
            notes.append(
                f"controller column(s) {', '.join(clash)} (they clash with canonical ones)"
            )
        src = ctl[["t", *keep]].sort_values("t", kind="stable").astype(np.float64)
        table = pd.merge_asof(table, src, on="t", direction="backward")
    if "truth" in log:
        notes.append("the truth stream (no place in a canonical CSV)")
    if log.metadata.start_ns:
        notes.append(
            f"the absolute start ({log.metadata.start_ns} ns; a canonical CSV holds relative time)"
        )
    others = other_topics(log)
    if others:
        notes.append(describe_topics(others, "a canonical CSV holds the canonical streams only"))
    return table, notes


@dataclass(frozen=True)
class CsvWriter:
    """Write the canonical wide CSV that :mod:`flightlog.importers.csv.canonical` reads."""

    name: str = "csv"

    def write(self, log: FlightLog, path: Path) -> Path:
        """Write ``log`` to ``path`` atomically; return ``path``."""
        if log.metadata.source:
            ensure_not_input(path, [Path(log.metadata.source)])
        table, notes = wide_table(log)
        prov = log.metadata.extra.get(provenance.KEY)
        side = provenance.sidecar(path)
        with atomic_path(path) as tmp:
            table.to_csv(tmp, index=False)
        if prov:
            with atomic_path(side) as tmp:
                tmp.write_text(provenance.sidecar_text(prov), encoding="utf-8")
        elif side.is_file() and provenance.read_sidecar(path)[0] is not None:
            side.unlink()  # an older log's provenance must not stick to this one
        not_carried(path, notes)
        return path


WRITER = CsvWriter()
