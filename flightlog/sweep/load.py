"""A sweep file read: parsed (:mod:`.spec`), its scenario found and its corner throws built as a
worker would (:mod:`.feasible`), before any work starts."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from controller.config import read_toml
from controller.errors import ParameterError
from flightlog.sweep.feasible import check_throws, scenario_source
from flightlog.sweep.spec import SweepSpec, parse_spec


def load_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file, its scenario and the throws its ranges allow."""
    p = Path(path)
    data = read_toml(p)
    try:
        spec = parse_spec(data, base=p.parent, text=p.read_text())
        scenario = scenario_source(spec.scenario, p.parent)
        spec = dataclasses.replace(spec, scenario=scenario, source_path=str(p))
        check_throws(spec)
    except ParameterError as err:
        raise ParameterError(f"{p}: {err.key}", err.reason) from None
    return spec
