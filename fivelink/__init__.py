"""fivelink: static musculoskeletal optimization of the human thumb, after the virtual
five-link model of Giurintano, Hollister et al. (Med Eng Phys 1995).

The heavy parts (Pinocchio, CasADi, cvxpy) load on first use of the names that need them.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_LAZY = {
    "build_thumb_model": "model",
    "q_from_angles": "model",
    "axis_pair_geometry": "model",
    "body_placements": "model",
    "ThumbModel": "model",
    "compile_paths": "paths",
    "lengths_and_moment_arms": "paths",
    "moment_arms_batch": "paths",
    "moment_arms_geometric": "paths",
    "node_forces": "paths",
    "PathModel": "paths",
    "load_skeleton": "io",
    "load_tendon": "io",
    "load_tendons": "io",
    "load_posture": "io",
    "available": "io",
    "JOINT_NAMES": "spec",
    "BODY_NAMES": "spec",
    "MUSCLE_NAMES": "spec",
    "PCSA_SETS": "spec",
    "FivelinkError": "exceptions",
    "build_problem": "problem",
    "solve": "solvers",
    "SOLVERS": "solvers",
    "joint_reactions": "reactions",
    "run_posture": "report",
    "run_report": "report",
    "build_scene": "scene",
    "view": "viz",
}

__all__ = sorted([*_LAZY, "__version__"])


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    raise AttributeError(f"module 'fivelink' has no attribute '{name}'")
