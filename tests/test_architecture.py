"""The shape of the house: numerics packages know nothing of files or the CLI."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("package", ["controller", "plant"])
def test_numerics_do_not_import_flightlog_or_cli(package: str) -> None:
    offenders = []
    for path in (REPO / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            offenders += [
                f"{path.name}: {n}" for n in names if n.split(".")[0] in ("flightlog", "cli")
            ]
    assert offenders == []


def test_every_package_ships_py_typed() -> None:
    for package in ("controller", "plant", "flightlog", "cli"):
        assert (REPO / package / "py.typed").is_file()
