"""Golden-log regression: replay sample logs and compare their Traces with stored goldens.

Layout: a golden ``NAME.golden.parquet`` covers every sibling log whose name is
``NAME.<anything>`` (``NAME.mcap``, ``NAME.bag``, ``NAME.csv``, ``NAME.ros2-sqlite/``,
...) that an importer recognises.  Every format of the same throw must replay to
the same Trace, so each is compared with the one golden.

Tolerances are absolute, per signal group (:data:`DEFAULT_TOLERANCES`), chosen
far above float64 noise from a different libm or CPU and far below any change
of behaviour a controller edit would make.  A signal *departs* where
``|replayed - golden| > tolerance`` (NaN against non-NaN departs too); the
report gives each signal's worst difference and the first time it departs.

A golden remembers the settings it was made with (:class:`GoldenSettings`:
the controller parameters, hence the variant, and the import options: topic
map or CSV column map, topics, time source) in its metadata; ``check`` and
``update`` replay with those unless the caller gives others.  Goldens written
before settings were recorded fall back to the parameters their Trace carries.

Goldens are regression baselines produced by this code, not a correctness
oracle: they say a change altered the output, not that either output is right;
correctness is checked against scipy, closed forms and the paper's own numbers.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller import ControllerParams, Trace
from flightlog.errors import FlightlogError, ParameterError
from flightlog.importers import ImportOptions, detect_format
from flightlog.run.replay import replay
from flightlog.run.trace_io import read_trace, write_trace

GOLDEN_SUFFIX = ".golden.parquet"

DEFAULT_TOLERANCES: dict[str, float] = {
    "t": 1e-9,
    "acc_norm": 1e-9,
    "gamma_*": 1e-7,
    "q_*": 1e-7,
    "err_*": 1e-6,
    "tau_*": 1e-6,
    "F": 1e-6,
    "f_*": 1e-6,
    "omega_*": 1e-3,
    "z": 1e-6,
    "z_d": 1e-6,
    "z_dot": 1e-6,
    "cos_xy": 1e-7,
    "gyro_*": 1e-9,
}
"""Absolute tolerance per signal (glob patterns), in the signal's SI unit."""


def tolerance_for(name: str, overrides: dict[str, float] | None = None) -> float:
    """Tolerance of signal ``name``: the first matching override, then the defaults."""
    for table in (overrides or {}, DEFAULT_TOLERANCES):
        for pattern, tol in table.items():
            if fnmatch.fnmatchcase(name, pattern):
                return tol
    return 1e-6


@dataclass(frozen=True)
class SignalDiff:
    """How one signal of a replay compares with its golden."""

    name: str
    worst: float
    t_worst: float
    first_departure: float | None
    tolerance: float

    @property
    def departs(self) -> bool:
        """True when the signal exceeds its tolerance anywhere."""
        return self.first_departure is not None


@dataclass
class Comparison:
    """A replayed log against its golden."""

    log: Path
    golden: Path
    signals: list[SignalDiff] = field(default_factory=list)
    error: str | None = None

    @property
    def passed(self) -> bool:
        """No error and no signal departs."""
        return self.error is None and not any(s.departs for s in self.signals)


def compare_traces(
    trace: Trace, golden: Trace, overrides: dict[str, float] | None = None
) -> list[SignalDiff]:
    """Per-signal comparison; a length mismatch departs at the first missing tick."""
    n = min(len(trace), len(golden))
    t = golden.time[:n]
    out: list[SignalDiff] = []
    for name in golden.columns:
        a = trace[name][:n]
        b = golden[name][:n]
        tol = tolerance_for(name, overrides)
        diff = np.abs(a - b)
        nan_mismatch = np.isnan(a) != np.isnan(b)
        diff = np.where(np.isnan(a) & np.isnan(b), 0.0, diff)
        diff = np.where(nan_mismatch, np.inf, diff)
        bad = np.flatnonzero(diff > tol)
        first = float(t[bad[0]]) if len(bad) else None
        if len(trace) != len(golden) and first is None:
            first = float(golden.time[n]) if len(golden) > n else float(trace.time[n])
        i = int(np.argmax(diff)) if n else 0
        out.append(
            SignalDiff(name, float(diff[i]) if n else 0.0, float(t[i]) if n else 0.0, first, tol)
        )
    return out


SETTINGS_KEY = "golden_settings"
"""The metadata key under which a golden records its settings."""


@dataclass(frozen=True)
class GoldenSettings:
    """What a golden was replayed with: controller parameters and import options.

    ``mapping`` is relative to the golden's folder when it lies under it.
    """

    params: ControllerParams = field(default_factory=ControllerParams)
    mapping: str | None = None
    topics: tuple[tuple[str, str], ...] = ()
    time_source: str = "log"

    def options(self, folder: Path) -> ImportOptions:
        """The import options, the mapping resolved against the golden's ``folder``."""
        mapping = None if self.mapping is None else folder / self.mapping
        return ImportOptions(
            topics=dict(self.topics), time_source=self.time_source, mapping=mapping, progress=False
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form stored in the golden's metadata."""
        return {
            "variant": self.params.variant,
            "params": self.params.to_mapping(),
            "mapping": self.mapping,
            "topics": dict(self.topics),
            "time_source": self.time_source,
        }

    @classmethod
    def from_trace(cls, golden: Trace, path: Path) -> GoldenSettings:
        """The settings a golden recorded (older goldens: the parameters their Trace carries)."""
        meta = golden.metadata
        rec = meta.get(SETTINGS_KEY) or {"params": meta.get("params")}
        try:
            params = (
                ControllerParams.from_mapping(rec["params"])
                if rec.get("params")
                else ControllerParams()
            )
        except ParameterError as err:
            raise ParameterError(
                f"{path}: recorded {err.key}", f"{err.reason} (rewrite it: golden update --force)"
            ) from None
        topics = tuple(sorted((str(k), str(v)) for k, v in (rec.get("topics") or {}).items()))
        return cls(params, rec.get("mapping"), topics, str(rec.get("time_source") or "log"))

    @classmethod
    def given(
        cls, params: ControllerParams, options: ImportOptions | None, folder: Path
    ) -> GoldenSettings:
        """Settings from a caller's parameters and options (the mapping made relative)."""
        options = options or ImportOptions()
        mapping = None
        if options.mapping is not None:
            m = Path(options.mapping).resolve()
            try:
                mapping = str(m.relative_to(folder.resolve()))
            except ValueError:
                mapping = str(m)
        topics = tuple(sorted(options.topics.items()))
        return cls(params, mapping, topics, options.time_source)


def _settings(
    golden: Trace,
    path: Path,
    params: ControllerParams | None,
    options: ImportOptions | None,
) -> GoldenSettings:
    """The golden's own settings, with what the caller gave in their place."""
    own = GoldenSettings.from_trace(golden, path)
    if params is None and options is None:
        return own
    given = GoldenSettings.given(params or own.params, options, path.parent)
    if options is None:
        return GoldenSettings(given.params, own.mapping, own.topics, own.time_source)
    return given


def golden_pairs(directory: Path) -> list[tuple[Path, Path]]:
    """Every (log, golden) pair under ``directory``."""
    pairs: list[tuple[Path, Path]] = []
    for golden in sorted(directory.rglob(f"*{GOLDEN_SUFFIX}")):
        stem = golden.name[: -len(GOLDEN_SUFFIX)]
        for entry in sorted(golden.parent.iterdir()):
            if entry == golden or not entry.name.startswith(stem + "."):
                continue
            if entry.name.endswith((".json", ".md", ".toml", GOLDEN_SUFFIX)):
                continue
            try:
                detect_format(entry)
            except FlightlogError:
                continue
            pairs.append((entry, golden))
    return pairs


def check(
    directory: Path,
    params: ControllerParams | None = None,
    overrides: dict[str, float] | None = None,
    options: ImportOptions | None = None,
) -> list[Comparison]:
    """Replay every sample log under ``directory`` and compare with its golden.

    Each log is replayed with its golden's recorded settings; ``params`` /
    ``options``, when given, replace them (to see what a change would do).
    """
    results: list[Comparison] = []
    for log, golden_path in golden_pairs(directory):
        comp = Comparison(log, golden_path)
        try:
            golden = read_trace(golden_path)
            settings = _settings(golden, golden_path, params, options)
            trace = replay(log, settings.params, settings.options(golden_path.parent)).trace
            comp.signals = compare_traces(trace, golden, overrides)
        except FlightlogError as err:
            comp.error = str(err)
        results.append(comp)
    return results


def primary_log(golden: Path, pairs: list[tuple[Path, Path]]) -> Path:
    """The log a golden is regenerated from: MCAP first, then CSV, then any."""
    logs = [log for log, g in pairs if g == golden]
    for suffix in (".mcap", ".csv"):
        for log in logs:
            if log.suffix == suffix:
                return log
    return logs[0]


def update(
    directory: Path,
    params: ControllerParams | None = None,
    overrides: dict[str, float] | None = None,
    options: ImportOptions | None = None,
    write: bool = True,
) -> list[Comparison]:
    """Rewrite every golden from its primary log; returns what changed (old vs new).

    The settings are the golden's own unless ``params``/``options`` are given;
    they are recorded in the new golden.  ``write=False`` only compares.
    """
    pairs = golden_pairs(directory)
    changes: list[Comparison] = []
    for golden_path in sorted({g for _, g in pairs}):
        log = primary_log(golden_path, pairs)
        comp = Comparison(log, golden_path)
        try:
            old: Trace | None = read_trace(golden_path)
        except FlightlogError as err:
            old, comp.error = None, f"old golden unreadable: {err}"
        if old is not None:
            settings = _settings(old, golden_path, params, options)
        else:
            settings = GoldenSettings.given(params or ControllerParams(), options, directory)
        new = replay(log, settings.params, settings.options(golden_path.parent)).trace
        new.metadata[SETTINGS_KEY] = settings.to_dict()
        if old is not None:
            comp.signals = compare_traces(new, old, overrides)
        if write:
            write_trace(new, golden_path)
        changes.append(comp)
    return changes


def format_table(
    results: list[Comparison], only_departing: bool = False, verbose: bool = False
) -> str:
    """Per log one line when it matches; the worst signals and first departures when not."""
    lines: list[str] = []
    for comp in results:
        status = "ok" if comp.passed else ("ERROR" if comp.error else "DEPARTS")
        lines.append(f"{status:8} {comp.log}  (golden {comp.golden.name})")
        if comp.error:
            lines.append(f"         {comp.error}")
            continue
        ranked = sorted(comp.signals, key=lambda s: -s.worst / s.tolerance)
        if comp.passed and ranked and not verbose:
            w = ranked[0]
            if w.worst == 0.0:
                lines[-1] += "  identical"
            else:
                lines[-1] += f"  worst: {w.name} {w.worst:.3g} (tolerance {w.tolerance:.1g})"
            continue
        shown = [s for s in ranked if s.departs] if only_departing else ranked[:8]
        if not shown:
            continue
        pad = " " * 9
        head = f"{'worst |diff|':>14}{'at t [s]':>10}{'tolerance':>11}{'departs':>12}"
        lines.append(f"{pad}{'signal':<12}{head}")
        for s in shown:
            dep = "-" if s.first_departure is None else f"{s.first_departure:.3f} s"
            worst = f"{s.worst:>14.3g}{s.t_worst:>10.3f}"
            lines.append(f"{pad}{s.name:<12}{worst}{s.tolerance:>11.1g}{dep:>12}")
    return "\n".join(lines)
