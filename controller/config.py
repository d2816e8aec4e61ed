"""Frozen dataclasses to and from TOML-shaped mappings, with errors that name the key.

Used by every parameter set (controller gains, airframes, actuator scalings) and
by the plant's scenarios.  The expected type of a field is read from its default
value: a float field takes a number (an int is accepted, a bool or a string is
not), a tuple field takes a list of the same length and nesting, a string field
takes a string, a nested dataclass takes a table.  Unknown keys are errors.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

import tomli_w

from controller.errors import ParameterError

T = TypeVar("T")


def _check_number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(key, f"expected a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise ParameterError(key, f"must be finite, got {value!r}")
    return float(value)


def _convert(key: str, default: Any, value: Any) -> Any:
    """Convert ``value`` to the shape of ``default`` or raise naming ``key``."""
    if dataclasses.is_dataclass(default) and not isinstance(default, type):
        if not isinstance(value, Mapping):
            raise ParameterError(key, f"expected a table, got {type(value).__name__}")
        return from_mapping(type(default), value, prefix=key)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParameterError(key, f"expected true or false, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(default, bool):
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(key, f"expected an integer, got {value!r}")
        return value
    if isinstance(default, float):
        return _check_number(key, value)
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParameterError(key, f"expected a string, got {value!r}")
        return value
    if isinstance(default, tuple):
        if not isinstance(value, (list, tuple)):
            raise ParameterError(key, f"expected a list of {len(default)}, got {value!r}")
        if len(value) != len(default):
            raise ParameterError(key, f"expected {len(default)} values, got {len(value)}")
        return tuple(
            _convert(f"{key}[{i}]", d, v)
            for i, (d, v) in enumerate(zip(default, value, strict=True))
        )
    raise ParameterError(key, f"unsupported field type {type(default).__name__}")


def field_defaults(cls: type[Any]) -> dict[str, Any]:
    """Default value of every field of dataclass ``cls`` (all fields must have one)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            out[f.name] = f.default
        elif f.default_factory is not dataclasses.MISSING:
            out[f.name] = f.default_factory()
    return out


def from_mapping(cls: type[T], data: Mapping[str, Any], prefix: str = "") -> T:
    """Build dataclass ``cls`` from a TOML-shaped mapping; missing keys keep defaults."""
    defaults = field_defaults(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        full = f"{prefix}.{key}" if prefix else key
        if key not in defaults:
            known = ", ".join(sorted(defaults))
            raise ParameterError(full, f"unknown key (known keys: {known})")
        kwargs[key] = _convert(full, defaults[key], value)
    return cls(**kwargs)


def to_mapping(obj: Any) -> dict[str, Any]:
    """A dataclass as a TOML-ready mapping (tuples become lists)."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    result = plain(obj)
    assert isinstance(result, dict)
    return result


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, turning syntax errors into a :class:`ParameterError`."""
    p = Path(path)
    if p.exists() and not p.is_file():  # a FIFO would block, /dev/zero never ends
        raise ParameterError(str(p), "not a regular file (a directory, FIFO or device)")
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as err:
        raise ParameterError(str(p), "file not found") from err
    except UnicodeDecodeError as err:
        raise ParameterError(str(p), f"not UTF-8 text (byte {err.start})") from err
    except tomllib.TOMLDecodeError as err:
        raise ParameterError(str(p), f"not valid TOML: {err}") from err


def write_toml(path: str | Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as TOML (atomically: temporary name, then rename)."""
    p = Path(path)
    tmp = p.with_name(f".{p.name}.tmp")
    with tmp.open("wb") as fh:
        tomli_w.dump(dict(data), fh)
    tmp.replace(p)
