"""Monte Carlo sensitivity of forces and joint reactions to the uncertain geometry: spreads
(``spreads``), draws to model variants (``sampling``), the batched runs (``run``), statistics
and Sobol indices (``stats``) and the report (``report``)."""

from __future__ import annotations

from .report import format_sensitivity, load_saved, save, summarize
from .run import Sensitivity, run_sensitivity
from .spreads import GROUPS, Spreads, default_spreads, parse_vary

__all__ = [
    "GROUPS",
    "Sensitivity",
    "Spreads",
    "default_spreads",
    "format_sensitivity",
    "load_saved",
    "parse_vary",
    "run_sensitivity",
    "save",
    "summarize",
]
