"""A package's public names imported on first use, so that importing one light submodule
(``controller.errors``, ``flightlog.claims``) does not load numba or pandas.

A package's ``__init__`` lists where each public name lives and installs the hook::

    install(__name__, {"Trace": "controller.trace", ...})

``from pkg import Trace`` and ``pkg.Trace`` then import ``controller.trace`` the first
time and keep the value (a module ``__getattr__``, PEP 562).  No public name may share
its spelling with one of the package's submodules: importing that submodule would bind
the module over the name.  ``python -X importtime -m cli.main --help`` shows the gain.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def install(package: str, names: Mapping[str, str]) -> None:
    """Make ``package`` (its ``__name__``) import each of ``names`` from its module on use."""
    namespace = sys.modules[package].__dict__
    lazy = dict(names)

    def __getattr__(name: str) -> object:
        where = lazy.get(name)
        if where is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *lazy})

    hooks: dict[str, Callable[..., object]] = {"__getattr__": __getattr__, "__dir__": __dir__}
    namespace.update(hooks)
