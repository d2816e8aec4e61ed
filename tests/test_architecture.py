"""The shape of the house: numerics packages know nothing of files or the CLI."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("package", ["controller", "plant", "sim"])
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
    for package in ("controller", "plant", "sim", "flightlog", "cli"):
        assert (REPO / package / "py.typed").is_file()


PACKAGES_WITH_API = [
    "controller",
    "plant",
    "sim",
    "flightlog",
    "flightlog.importers",
    "flightlog.writers",
    "flightlog.report",
    "flightlog.sweep",
]


@pytest.mark.parametrize("package", PACKAGES_WITH_API)
def test_every_name_in_all_imports(package: str) -> None:
    import importlib

    module = importlib.import_module(package)
    names = getattr(module, "__all__", None)
    assert names, f"{package} has no __all__"
    missing = [n for n in names if not hasattr(module, n)]
    assert missing == [], f"{package}.__all__ names what it does not define: {missing}"
    assert len(set(names)) == len(names)


def test_cli_variants_are_the_controllers() -> None:
    import argparse

    from cli.common import add_param_options
    from controller.params import VARIANTS

    parser = argparse.ArgumentParser()
    add_param_options(parser)
    (action,) = [a for a in parser._actions if a.dest == "variant"]
    assert tuple(action.choices or ()) == tuple(VARIANTS)
