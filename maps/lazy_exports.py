"""Lazy package exports (PEP 562): a package's ``__init__`` names what it exports and from
which submodule, and a submodule is imported only when one of its names is first used.
``quadlab.maps.errors`` (or any other submodule) then imports without the compiled kernels
behind the package's other names, which is what keeps the command line's start cheap."""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_exports(
    package: str, exports: dict[str, str]
) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """(``__getattr__``, ``__dir__``) for ``package`` exporting ``exports`` (name -> the
    submodule, relative to the package, that defines it)."""

    def getattr_(name: str) -> object:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(f"{package}.{module}"), name)

    def dir_() -> list[str]:
        return sorted(exports)

    return getattr_, dir_
