"""Presenting outcomes: text tables (``text``), JSON and CSV (``export``), the what-if columns
(``whatif``), the comparison with the paper (``compare``), figures (``plots``, matplotlib
imported on first use), and the soft-tissue models' tables and figures (``cmc``, ``carpus``:
imported by their commands, not here)."""

from __future__ import annotations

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
