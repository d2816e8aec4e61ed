"""A simulated log names the controller that flew it, in every format, and replay says so."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import pytest

from controller import ControllerParams
from controller.errors import FlightlogWarning
from flightlog.importers import open_log
from flightlog.log import provenance
from flightlog.run.replay import replay
from flightlog.run.to_log import result_to_log
from flightlog.writers import write_log
from plant.builtin import paper_test_1
from sim import SimResult, simulate

FORMATS = [
    ("t.mcap", None),
    ("t.bag", None),
    ("t.csv", None),
    ("bag2", "ros2bag"),
    ("bag2m", "ros2bag-mcap"),
    ("bag2z", "ros2bag-zstd"),
]


@pytest.fixture(scope="module")
def flown() -> SimResult:
    short = paper_test_1().replace(duration=9.0)
    return simulate(short, ControllerParams(variant="robust"), seed=3)  # an old name


def _write(result: SimResult, path: Path, fmt: str | None) -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlightlogWarning)  # CSV: no place for the truth
        return write_log(result_to_log(result, truth_rate=25.0), path, fmt)


@pytest.mark.parametrize(("name", "fmt"), FORMATS)
def test_every_format_carries_the_provenance(
    flown: SimResult, tmp_path: Path, name: str, fmt: str | None
) -> None:
    out = _write(flown, tmp_path / name, fmt)
    prov = open_log(out).metadata.extra[provenance.KEY]
    assert prov["variant"] == "paper-errata-gated"  # the current name of "robust"
    assert prov["params_digest"] == ControllerParams().digest()  # robust is the default now
    assert (prov["scenario"], prov["seed"], prov["plant_airframe"]) == (
        "paper-test-1", 3, "ardrone2",
    )  # fmt: skip
    assert ControllerParams.from_mapping(prov["params"]) == flown.params


@pytest.mark.parametrize(("name", "fmt"), [FORMATS[0], FORMATS[1], FORMATS[2], FORMATS[3]])
def test_replaying_with_other_settings_warns_once(
    flown: SimResult, tmp_path: Path, name: str, fmt: str | None
) -> None:
    out = _write(flown, tmp_path / name, fmt)
    same = replay(out)  # the default is the controller that flew it
    assert not [w for w in same.log.metadata.warnings if "flown by" in w]
    assert same.trace.metadata["flown_by"]["variant"] == "paper-errata-gated"
    other = replay(out, ControllerParams(variant="paper"))
    notes = [w for w in other.log.metadata.warnings if "flown by" in w]
    assert len(notes) == 1
    assert notes[0].startswith("flown by paper-errata-gated (parameters ")
    assert "replayed with paper (parameters " in notes[0]
    assert notes[0] in other.trace.metadata["warnings"]


def test_same_variant_other_parameters_names_what_differs(flown: SimResult, tmp_path: Path) -> None:
    out = _write(flown, tmp_path / "t.mcap", None)
    p = ControllerParams()
    slower = p.replace(airframe=dataclasses.replace(p.airframe, esc_startup=0.5))
    (note,) = [w for w in replay(out, slower).log.metadata.warnings if "flown by" in w]
    assert note.endswith("they differ in airframe.esc_startup")


def test_a_foreign_csv_sidecar_is_ignored_with_a_warning(flown: SimResult, tmp_path: Path) -> None:
    out = _write(flown, tmp_path / "t.csv", None)
    side = provenance.sidecar(out)
    assert side.name == "t.csv.json" and json.loads(side.read_text())["variant"]
    side.write_text('{"something": "else"}')
    log = open_log(out)
    assert provenance.KEY not in log.metadata.extra
    assert any("not a flightlog provenance sidecar" in w for w in log.metadata.warnings)


def test_a_recorded_log_has_no_provenance_and_no_warning() -> None:
    log = Path(__file__).resolve().parents[2] / "sample_logs" / "synthetic-throw.csv"
    result = replay(log, ControllerParams(variant="paper"))
    assert provenance.KEY not in result.log.metadata.extra
    assert not [w for w in result.log.metadata.warnings if "flown by" in w]
    assert "flown_by" not in result.trace.metadata
