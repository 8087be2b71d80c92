"""The CMC1 joint as sliding surfaces (paper 000: Synek, Settles, Stillfried): the trapezium
fixed, the first metacarpal free in 6 DOF, driven by cartilage contact, ligaments and Hill
muscles (:mod:`fivelink.tissue` elements), its forward dynamics, the paper's experiments, and
fixed axes fitted to the motion beside the five-link model's."""

from .experiments import fixed_axes, rom, single_muscle_table
from .model import CmcModel, build_cmc_model
from .sim import Simulation, equilibrium_start, simulate

__all__ = [
    "CmcModel",
    "Simulation",
    "build_cmc_model",
    "equilibrium_start",
    "fixed_axes",
    "rom",
    "simulate",
    "single_muscle_table",
]
