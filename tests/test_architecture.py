"""The shape of the house: numerics packages know nothing of files or the CLI, no two files
import each other (directly or round a circle), and no layer imports one above it."""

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


LAYERS = [
    ("controller",),
    ("plant",),
    ("sim",),
    ("flightlog.errors", "flightlog.claims", "flightlog.progress", "flightlog.fileio"),
    ("flightlog.log",),
    ("flightlog.importers",),
    ("flightlog.writers",),
    ("flightlog.run",),
    ("flightlog.report",),
    ("flightlog.sweep",),
    ("flightlog.batch", "flightlog.tune"),
    ("flightlog",),  # the package's facade (its __init__): the public API
    ("cli",),
]
"""Lowest first: a module may import its own layer and those below, never one above."""
ROOTS = ("controller", "plant", "sim", "flightlog", "cli")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import that runs: at the top and inside functions, not under TYPE_CHECKING
    (those are for the type checker only and never execute)."""
    found: list[ast.Import | ast.ImportFrom] = []
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node):
            stack.extend(node.orelse)
            continue
        if isinstance(node, ast.Import | ast.ImportFrom):
            found.append(node)
        stack.extend(ast.iter_child_nodes(node))
    return found


def import_graph() -> dict[str, set[str]]:
    """module -> the package modules it imports (``from pkg import submodule`` counts as the
    submodule; relative imports are resolved)."""
    modules = {_module_name(p): p for r in ROOTS for p in (REPO / r).rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets: set[str] = set()
        for node in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
                continue
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                targets.add(sub if sub in modules else base)
        graph[name] = {t for t in targets if t in modules and t != name}
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _layer(module: str) -> int:
    best, rank = -1, -1
    for i, names in enumerate(LAYERS):
        for n in names:
            if (module == n or module.startswith(n + ".")) and len(n) > best:
                best, rank = len(n), i
    assert rank >= 0, f"{module} is in no layer of LAYERS"
    return rank


def test_the_import_graph_sees_what_it_should() -> None:
    graph = import_graph()
    assert "flightlog.importers.ros.wiring" in graph["flightlog.importers.ros.bags"]
    assert "flightlog.run.replay" in graph["flightlog.batch.runner"]  # a function-level import
    assert "flightlog.log.notebook" in graph["flightlog.log.types"]  # inside a method
    assert "flightlog.log.types" not in graph["flightlog.log.notebook"]  # under TYPE_CHECKING
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_circle_of_imports_between_files() -> None:
    assert _cycles(import_graph()) == []


def test_no_layer_imports_one_above_it() -> None:
    upward = [
        f"{m} -> {t}"
        for m, targets in import_graph().items()
        for t in sorted(targets)
        if _layer(t) > _layer(m)
    ]
    assert upward == []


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


@pytest.mark.parametrize("package", ["controller", "flightlog"])
def test_no_lazy_public_name_is_also_a_submodule(package: str) -> None:
    """Importing such a submodule would bind the module over the name (lazy_exports)."""
    import importlib
    import pkgutil

    module = importlib.import_module(package)
    submodules = {m.name for m in pkgutil.iter_modules(module.__path__)}
    assert sorted(set(module.__all__) & submodules) == []


def test_cli_variants_are_the_controllers() -> None:
    import argparse

    from cli.common import add_param_options
    from controller.params import VARIANTS

    parser = argparse.ArgumentParser()
    add_param_options(parser)
    (action,) = [a for a in parser._actions if a.dest == "variant"]
    assert tuple(action.choices or ()) == tuple(VARIANTS)
