"""Where the shipped data directories are: in the wheel (``fivelink/_data``) or, in a source
checkout, at the top of the repository."""

from __future__ import annotations

import functools
from pathlib import Path

_PKG = Path(__file__).resolve().parent


@functools.cache  # the package does not move while it runs
def data_dir(kind: str) -> Path:
    """Directory of shipped data files of a kind: ``postures``, ``tendons`` or ``models``."""
    for candidate in (_PKG / "_data" / kind, _PKG.parent / kind):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"fivelink data directory '{kind}' not found next to {_PKG}")


DEFAULT_MODEL = "hollister-ruhm"
