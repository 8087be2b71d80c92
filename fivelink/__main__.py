"""``python -m fivelink``."""

from .cli import entry

entry()
