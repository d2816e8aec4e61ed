"""A package's public names imported on first use, so that importing one light submodule
(``controller.errors``, ``flightlog.claims``) does not load numba or pandas.

A package's ``__init__`` lists where each public name lives and installs the hook::

    install(__name__, {"Trace": "controller.trace", ...})

``from pkg import Trace`` and ``pkg.Trace`` then import ``controller.trace`` the first
time and keep the value.  Where a public name is also a submodule's name
(``flightlog.run.replay`` the function, in ``flightlog/run/replay.py``), the function stays the
package's attribute once ``flightlog.run.replay`` the module is imported, as it did when the
package imported it eagerly.  ``python -X importtime -m cli.main --help`` shows the gain.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Mapping


class _LazyPackage(types.ModuleType):
    """A package module whose public names are imported on first access."""

    _lazy_names: Mapping[str, str]

    def __getattr__(self, name: str) -> object:
        where = self.__dict__.get("_lazy_names", {}).get(name)
        if where is None:
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(where), name)
        self.__dict__[name] = value
        return value

    def __setattr__(self, name: str, value: object) -> None:
        # the import system binds a submodule to its parent's attribute after loading it;
        # a public name of the same spelling (a function) keeps its place
        lazy = self.__dict__.get("_lazy_names", {})
        submodule = (
            isinstance(value, types.ModuleType) and value.__name__ == f"{self.__name__}.{name}"
        )
        if submodule and name in lazy:
            return
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *self.__dict__.get("_lazy_names", {})})


def install(package: str, names: Mapping[str, str]) -> None:
    """Make ``package`` (its ``__name__``) import each of ``names`` from its module on use."""
    module = sys.modules[package]
    module.__dict__["_lazy_names"] = dict(names)
    module.__class__ = _LazyPackage
