"""Which controller flew a simulated log, kept with the log through every format.

A simulated log (:func:`flightlog.run.to_log.result_to_log`) records in
``LogMetadata.extra["provenance"]`` the controller that flew it: its variant,
the digest of its parameters (:meth:`controller.ControllerParams.digest`), the
full parameter set, the scenario, the noise seed and the plant's airframe.
Every writer stores it and every importer reads it back into the same key:

* MCAP: the ``flightlog`` metadata record, key ``provenance`` (JSON);
* ROS 2 bag: ``metadata.yaml`` custom data ``flightlog.provenance`` (JSON);
* ROS 1 bag: one ``std_msgs/String`` message on :data:`ROS_TOPIC` (JSON), latched
  at the first stamp (a ROS 1 bag has no other place for metadata);
* CSV: a sidecar ``NAME.csv.json`` beside the table (:func:`sidecar`).

Replaying the log with other settings says so, once (:func:`mismatch`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from controller import ControllerParams

KEY = "provenance"
"""The ``LogMetadata.extra`` key."""
ROS_TOPIC = "/flightlog/provenance"
"""The ROS 1 bag topic that carries it."""
SIDECAR_KIND = "flightlog provenance"


def record(
    params: ControllerParams, scenario: str, seed: int, plant_airframe: str
) -> dict[str, Any]:
    """The provenance of a log flown by ``params`` (JSON-ready)."""
    return {
        "variant": params.variant,
        "params_digest": params.digest(),
        "scenario": scenario,
        "seed": seed,
        "plant_airframe": plant_airframe,
        "params": params.to_mapping(),
    }


def encode(prov: Mapping[str, Any]) -> str:
    """As one JSON text (what every format stores)."""
    return json.dumps(dict(prov), sort_keys=True, separators=(",", ":"))


def decode(text: str | bytes) -> dict[str, Any] | None:
    """Back from :func:`encode`; None for text that is not a provenance record."""
    try:
        data = json.loads(text)
    except (ValueError, UnicodeDecodeError):
        return None
    if not isinstance(data, dict) or "variant" not in data or "params_digest" not in data:
        return None
    data.pop("kind", None)
    return data


def sidecar(path: Path) -> Path:
    """Where a CSV's provenance lives: ``NAME.csv`` -> ``NAME.csv.json``."""
    return path.with_name(path.name + ".json")


def sidecar_text(prov: Mapping[str, Any]) -> str:
    """The sidecar's content: the record, marked as flightlog's, readable by people."""
    return json.dumps({"kind": SIDECAR_KIND, **prov}, indent=1, sort_keys=True) + "\n"


def read_sidecar(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """A CSV's provenance sidecar: (record or None, a warning if one is there but unreadable)."""
    side = sidecar(path)
    if not side.is_file():
        return None, None
    try:
        text = side.read_text(encoding="utf-8")
    except OSError as err:
        return None, f"{side.name}: cannot read the provenance sidecar ({err.strerror or err})"
    prov = decode(text)
    if prov is None or SIDECAR_KIND not in text:
        return None, f"{side.name}: not a flightlog provenance sidecar; ignored"
    return prov, None


def _flat(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    out: dict[str, str] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = json.dumps(v, sort_keys=True)
    return out


def mismatch(prov: Mapping[str, Any] | None, params: ControllerParams) -> str | None:
    """One line when ``params`` is not the controller that flew the log, else None.

    "flown by robust, replayed with paper" in the words of issue 10: the
    variants (current names) and parameter digests, and, when only parameters
    differ, the first few that do.
    """
    from controller.params import canonical_variant

    if not prov:
        return None
    flown = canonical_variant(str(prov.get("variant", "?")))
    digest = str(prov.get("params_digest", "?"))
    if flown == params.variant and digest == params.digest():
        return None
    head = (
        f"flown by {flown} (parameters {digest}), "
        f"replayed with {params.variant} (parameters {params.digest()})"
    )
    recorded = prov.get("params")
    if flown != params.variant or not isinstance(recorded, Mapping):
        return head
    a, b = _flat(recorded), _flat(params.to_mapping())
    keys = [k for k in dict.fromkeys([*a, *b]) if a.get(k) != b.get(k)]
    more = f" and {len(keys) - 4} more" if len(keys) > 4 else ""
    return f"{head}; they differ in {', '.join(keys[:4])}{more}" if keys else head


__all__ = [
    "KEY",
    "ROS_TOPIC",
    "decode",
    "encode",
    "mismatch",
    "read_sidecar",
    "record",
    "sidecar",
    "sidecar_text",
]
