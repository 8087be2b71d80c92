"""The carpus model of paper 002 (Marai, Crisco, Laidlaw): six bones from a multi-posture
geometry, cartilage maps that just touch across the postures, fifteen wrapping ligament bundles,
and the scaphoid free among the five fixed bones (:mod:`fivelink.tissue` elements, shared with
:mod:`fivelink.cmc`)."""

from .experiments import EXPERIMENTS, run_experiments
from .geometry import CarpusGeometry, load_geometry
from .model import CarpusModel, build_carpus_model
from .sim import Simulation, parameter_check, simulate

__all__ = [
    "EXPERIMENTS",
    "CarpusGeometry",
    "CarpusModel",
    "Simulation",
    "build_carpus_model",
    "load_geometry",
    "parameter_check",
    "run_experiments",
    "simulate",
]
