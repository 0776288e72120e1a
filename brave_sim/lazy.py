"""Lazy public names for a package (PEP 562): importing the package loads none of its heavy
submodules; a name is imported from its submodule on first use and then kept."""
from __future__ import annotations

import importlib
from typing import Callable


def lazy_exports(package: str, exports: dict[str, str], namespace: dict) -> Callable[[str], object]:
    """The module `__getattr__` of `package`: `exports` maps a public name to the submodule
    (relative to `package`) that defines it; the value is cached in `namespace` (the package's
    globals()), so each name is looked up once."""
    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(f"{package}.{module}"), name)
        namespace[name] = value
        return value
    return __getattr__
