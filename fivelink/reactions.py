r"""Joint reactions at the CMC, MP and IP joints from free-body statics.

For each physical joint the distal part of the thumb (the bodies distal of the joint's
proximal bone) is a free body loaded by the applied load, the forces of the tendons on its
control points, and the reaction of the proximal bone's distal surface. The reaction is what
makes the sum zero:

.. math:: F_r = -\sum_k f_k, \qquad M_r = -\sum_k (p_k - c) \times f_k,

with the moment taken about the surface centre c (a landmark of the proximal bone, see
``[surfaces]`` in the model file). Reported in the trapezium frame and in a joint frame whose
z axis is the proximal bone's long axis n (pointing distally): compression = F_r . n (> 0
pushes the distal part distally, i.e. presses the surfaces together), shear = the rest.
Because the muscles balance the hinge moments, M_r has no component about that joint's hinge
axes (checked). Units: N and N·m inside; the report gives N and N·mm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import body_placements, dof_axes, point_in_world
from .paths import PathModel
from .problem import tendon_node_forces
from .solution import Solution
from .spec import SURFACE_NAMES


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


def _joint_frame(normal: np.ndarray, volar: np.ndarray) -> np.ndarray:
    z = normal / np.linalg.norm(normal)
    x = volar - (volar @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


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
    """The CMC, MP and IP reactions at a solution (see module docstring)."""
    thumb = pm.thumb
    q = solution.problem.q
    placements = body_placements(thumb, q)
    axis_pts, axis_dirs = dof_axes(thumb, placements)
    point_forces = external_point_forces(pm, solution, placements)
    out = {}
    for name in SURFACE_NAMES:
        surf = thumb.skeleton.surfaces[name]
        k0 = thumb.body_index(surf.proximal)
        first = thumb.body_index(surf.first_distal)
        centre = point_in_world(thumb, placements, surf.proximal, surf.centre)
        rot = placements[k0].rotation
        frame = _joint_frame(rot @ surf.normal, rot @ np.array([1.0, 0.0, 0.0]))
        total_f, total_m = np.zeros(3), np.zeros(3)
        for k, p, f in point_forces:
            if k >= first:
                total_f += f
                total_m += np.cross(p - centre, f)
        force, moment = -total_f, -total_m
        hinge = []
        for jname in thumb.surface_dofs(name):
            j = thumb.dof_names.index(jname)
            hinge.append((moment + np.cross(centre - axis_pts[j], force)) @ axis_dirs[j])
        out[name] = JointReaction(name, force, moment, centre, frame, np.array(hinge))
    return out
