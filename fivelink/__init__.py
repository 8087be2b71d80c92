"""fivelink: static musculoskeletal optimization of the human thumb, after the virtual
five-link model of Giurintano, Hollister et al. (Med Eng Phys 1995).

The public API is imported here directly (visible to IDEs and type checkers). Pinocchio and
CasADi load with it; cvxpy, scipy.optimize, matplotlib and meshcat load only when a backend,
the infeasibility diagnosis, a plot or a view needs them.
"""

from __future__ import annotations

from . import criteria, io, report, study, whatif
from .batch import STATUS_REASONS, BatchResult, PostureSolver, posture_solver, solve_batch
from .criteria import CRITERIA, SquaredForce, SquaredStress
from .exceptions import FivelinkError, InfeasibleLoad, SolverFailed
from .explore import explore
from .io import available, load_posture, load_skeleton, load_tendon, load_tendons
from .model import ThumbModel, axis_pair_geometry, body_placements, build_thumb_model, q_from_angles
from .paths import (
    PathModel,
    compile_paths,
    lengths_and_moment_arms,
    moment_arms_batch,
    moment_arms_geometric,
    node_forces,
)
from .problem import StressProblem, build_problem
from .reactions import JointReaction, joint_reactions
from .solution import Solution
from .solvers import BACKENDS, SOLVERS, available_solvers, solve
from .spec import BODY_NAMES, JOINT_NAMES, MUSCLE_NAMES, PCSA_SETS
from .study import (
    Outcome,
    PostureResult,
    Scenario,
    Study,
    run,
    run_posture,
    run_report,
    solve_posture,
    whatif_scenarios,
)
from .version import __version__
from .view import build_scene, view

__all__ = [
    "STATUS_REASONS",
    "BatchResult",
    "PostureSolver",
    "posture_solver",
    "solve_batch",
    "BACKENDS",
    "BODY_NAMES",
    "CRITERIA",
    "JOINT_NAMES",
    "MUSCLE_NAMES",
    "PCSA_SETS",
    "SOLVERS",
    "FivelinkError",
    "explore",
    "InfeasibleLoad",
    "JointReaction",
    "Outcome",
    "PathModel",
    "PostureResult",
    "Scenario",
    "Solution",
    "SolverFailed",
    "SquaredForce",
    "SquaredStress",
    "StressProblem",
    "Study",
    "ThumbModel",
    "__version__",
    "available",
    "available_solvers",
    "axis_pair_geometry",
    "body_placements",
    "build_problem",
    "build_scene",
    "build_thumb_model",
    "compile_paths",
    "criteria",
    "io",
    "joint_reactions",
    "lengths_and_moment_arms",
    "load_posture",
    "load_skeleton",
    "load_tendon",
    "load_tendons",
    "moment_arms_batch",
    "moment_arms_geometric",
    "node_forces",
    "q_from_angles",
    "report",
    "run",
    "run_posture",
    "run_report",
    "solve",
    "solve_posture",
    "study",
    "view",
    "whatif",
    "whatif_scenarios",
]
