"""Presenting outcomes: text tables (``text``), JSON and CSV (``export``), the what-if columns
(``whatif``), the comparison with the paper (``compare``), figures (``plots``, matplotlib
imported on first use), and the soft-tissue models' tables and figures (``cmc``, ``carpus``:
imported by their commands, not here).

The names below are imported from their modules on first use (PEP 562), so that a command
loads only the presentation it prints (``fivelink solve`` does not load the comparison with
the paper)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the API, as type checkers see it
    from .compare import Comparison, compare_paper, format_comparison
    from .export import (
        muscle_table,
        outcome_to_dict,
        result_to_csv,
        result_to_dict,
        study_to_csv,
        study_to_dict,
    )
    from .tables import format_table
    from .text import SURFACE_LABELS, format_report, format_result
    from .whatif import format_scenarios, restoration

#: Public name -> the module of this package that defines it.
_LAZY: dict[str, str] = {
    "Comparison": "compare",
    "compare_paper": "compare",
    "format_comparison": "compare",
    "muscle_table": "export",
    "outcome_to_dict": "export",
    "result_to_csv": "export",
    "result_to_dict": "export",
    "study_to_csv": "export",
    "study_to_dict": "export",
    "format_table": "tables",
    "SURFACE_LABELS": "text",
    "format_report": "text",
    "format_result": "text",
    "format_scenarios": "whatif",
    "restoration": "whatif",
}


#: The modules an eager ``import fivelink.report`` made attributes of the package (still
#: attributes: imported on first use).
_SUBMODULES = ("compare", "export", "tables", "text", "whatif")


def __getattr__(name: str):
    if name in _SUBMODULES:  # importing a submodule makes it an attribute of the package
        return importlib.import_module(f".{name}", __name__)
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


__all__ = [
    "SURFACE_LABELS",
    "Comparison",
    "compare_paper",
    "format_comparison",
    "format_report",
    "format_result",
    "format_scenarios",
    "format_table",
    "muscle_table",
    "outcome_to_dict",
    "restoration",
    "result_to_csv",
    "result_to_dict",
    "study_to_csv",
    "study_to_dict",
]
