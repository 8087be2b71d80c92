"""Export fivelink models to other tools: OpenSim (``osim``: the model; ``osim_setup``: the
coordinates, load and analysis setup files of one posture)."""

from .osim import OsimExport, export_osim
from .osim_setup import write_osim_setup

__all__ = ["OsimExport", "export_osim", "write_osim_setup"]
