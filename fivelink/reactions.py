r"""Joint reactions at the CMC, MP and IP joints from free-body statics.

For each physical joint the distal part of the thumb (the bodies distal of the joint's
proximal bone) is a free body loaded by the applied load, the forces of the tendons on its
control points, and the reaction of the proximal bone's distal surface. The reaction is what
makes the sum zero:

.. math:: F_r = -\sum_k f_k, \qquad M_r = -\sum_k (p_k - c) \times f_k,

with the moment taken about the surface centre c (a landmark of the proximal bone, see
``[surfaces]`` in the model file). The sums are linear in the muscle forces: the kernel
(:mod:`fivelink.kernel`) gives them as maps, checked against Pinocchio's RNEA in the tests. Reported in the trapezium frame and in a joint frame whose
z axis is the proximal bone's long axis n (pointing distally): compression = F_r . n (> 0
pushes the distal part distally, i.e. presses the surfaces together), shear = the rest.
Because the muscles balance the hinge moments, M_r has no component about that joint's hinge
axes (checked). Units: N and N·m inside; the report gives N and N·mm.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from .kernel.posture_map import PostureMap
from .paths import PathModel
from .problem import tendon_node_forces
from .records import fast_init
from .solution import Solution
from .spec import SURFACE_NAMES


@fast_init
@dataclass(frozen=True)
class JointReaction:
    """Reaction of a proximal bone's distal surface on the distal part of the thumb.

    Attributes:
        name: ``cmc``, ``mp`` or ``ip``.
        force: [N] (3,), trapezium frame.
        moment: [N·m] (3,), about ``centre``, trapezium frame.
        centre: Surface centre [m], trapezium frame.
        frame: Joint frame (3, 3), columns x, y, z; z = the proximal bone's long axis.
        hinge_moments: Components of the moment about the joint's equilibrium axes (its hinges,
            or the ball's three axes) [N·m]: zero.
    """

    name: str
    force: np.ndarray
    moment: np.ndarray
    centre: np.ndarray
    frame: np.ndarray
    hinge_moments: np.ndarray

    @property
    def force_joint(self) -> np.ndarray:
        """Force in the joint frame [N]: (shear x, shear y, compression)."""
        return self.frame.T @ self.force

    @property
    def moment_joint(self) -> np.ndarray:
        """Moment in the joint frame [N·m]."""
        return self.frame.T @ self.moment

    @property
    def compression(self) -> float:
        """Force along the proximal bone's long axis [N]; > 0 presses the joint together."""
        return float(self.force_joint[2])

    @property
    def shear(self) -> float:
        """Force across the proximal bone's long axis [N]."""
        return float(np.hypot(*self.force_joint[:2]))


def external_point_forces(
    pm: PathModel, solution: Solution, placements=None
) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Every external point force on the thumb at the solution: tendon node forces and the
    applied load, as (body index, point [m], force [N])."""
    problem = solution.problem
    forces = tendon_node_forces(pm, problem, solution.forces, placements)
    forces.append((problem.applied.body, problem.applied.point, problem.applied.force))
    return forces


def joint_reactions(pm: PathModel, solution: Solution) -> dict[str, JointReaction]:
    """The CMC, MP and IP reactions at a solution (see module docstring), from the kernel's
    linear maps F = A f + b |load|, M = C f + d |load| at the problem's posture."""
    problem = solution.problem
    out = problem.posture_map
    if out is None:
        raise ValueError("the problem has no kernel outputs (build it with build_problem)")
    forces = np.zeros(len(pm.names))
    forces[_columns(pm.names, problem.muscles)] = solution.forces
    fr, mr = out.reaction_maps.apply(forces, problem.load_n)
    centres = out.surface_centres.copy()
    axis_pts, axis_dirs = out.axis_points, out.axis_directions
    hinge = np.zeros(len(out.layout.dof_names))
    for j, k in enumerate(out.layout.dof_surfaces):
        hinge[j] = _moment_about(mr[k], centres[k], fr[k], axis_pts[j], axis_dirs[j])
    return reactions_from(out, fr, mr, hinge, centres)


def reactions_from(
    out: PostureMap,
    forces: np.ndarray,
    moments: np.ndarray,
    hinge: np.ndarray,
    centres: np.ndarray | None = None,
) -> dict[str, JointReaction]:
    """The reactions at the posture of ``out`` from their forces (3, 3) [N] and moments
    (3, 3) [N·m] about the surface centres (rows cmc, mp, ip; trapezium frame) and the
    moments about the equilibrium DOFs' axes (n_dof,) [N·m] (rows of the surface of each:
    ``layout.dof_surfaces``). The arrays become the reactions' own (not copied); the
    centres and frames are copies unless ``out`` is read-only (then views)."""
    private = not out.vector.flags.writeable
    if centres is None:
        centres = out.surface_centres if private else out.surface_centres.copy()
    frames = out.surface_frames if private else out.surface_frames.copy()
    rows = _surface_rows(out.layout.dof_surfaces)
    return {
        name: JointReaction(name, forces[k], moments[k], centres[k], frames[k], hinge[rows[k]])
        for k, name in enumerate(SURFACE_NAMES)
    }


@functools.lru_cache(maxsize=16)
def _surface_rows(dof_surfaces: tuple[int, ...]) -> tuple[slice | list[int], ...]:
    """Per surface, its DOFs' rows (a slice where they are consecutive, as in every model)."""
    out: list[slice | list[int]] = []
    for k in range(len(SURFACE_NAMES)):
        rows = [j for j, s in enumerate(dof_surfaces) if s == k]
        consecutive = rows and rows == list(range(rows[0], rows[-1] + 1))
        out.append(slice(rows[0], rows[-1] + 1) if consecutive else rows)
    return tuple(out)


@functools.lru_cache(maxsize=256)
def _columns(names: tuple[str, ...], muscles: tuple[str, ...]) -> list[int]:
    """The columns of ``muscles`` among ``names``."""
    return [names.index(name) for name in muscles]


def _moment_about(moment, centre, force, a, u) -> float:
    """(M + (c - a) x F) . u [N·m]: the reaction's moment about the axis through a along u
    (3-vectors in Python floats: faster than NumPy calls on arrays this small)."""
    mx, my, mz = moment.tolist()
    fx, fy, fz = force.tolist()
    rx, ry, rz = (centre - a).tolist()
    ux, uy, uz = u.tolist()
    return (
        (mx + ry * fz - rz * fy) * ux
        + (my + rz * fx - rx * fz) * uy
        + (mz + rx * fy - ry * fx) * uz
    )
