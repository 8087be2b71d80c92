"""Third-party modules imported on first attribute access, so that importing fivelink (and
the warm ``fivelink solve`` path, which runs the compiled kernel) loads neither Pinocchio nor
CasADi. Type checkers see the real modules (``TYPE_CHECKING`` imports at each use site)."""

from __future__ import annotations

import importlib
from types import ModuleType


class LazyModule:
    """A stand-in for a module that imports it on first use."""

    def __init__(self, name: str) -> None:
        self._name = name
        self._module: ModuleType | None = None

    def __getattr__(self, attr: str):
        if self._module is None:
            self._module = importlib.import_module(self._name)
        return getattr(self._module, attr)


casadi = LazyModule("casadi")
pinocchio = LazyModule("pinocchio")
