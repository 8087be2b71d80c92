"""Readers of every data file, one module per kind, all through the same validated table reader
(:class:`~fivelink.io.toml.Table`): errors name the file and the key. Files hold mm, deg and
cm^2; the readers convert to SI once."""

from __future__ import annotations

from .palsies import PALSY_FILE, palsies, palsy
from .paper import PAPER_FILE, load_paper
from .postures import load_posture
from .skeleton import load_skeleton
from .tendons import load_tendon, load_tendons
from .toml import Table, available, read_toml, resolve
from .transfers import load_transfer, recipient_tail

__all__ = [
    "PALSY_FILE",
    "PAPER_FILE",
    "Table",
    "available",
    "load_paper",
    "load_posture",
    "load_skeleton",
    "load_tendon",
    "load_tendons",
    "load_transfer",
    "palsies",
    "palsy",
    "read_toml",
    "recipient_tail",
    "resolve",
]
