r"""Statics of the external load: its moments about the hinge axes, and the Pinocchio
cross-checks (``J^T f`` and RNEA with external forces).

Sign: :math:`\tau_j = ((p - a_j) \times F) \cdot u_j` is the load's moment about hinge j,
positive when it would flex or abduct. Equilibrium of the thumb is :math:`R f + \tau = 0`.
Units: SI (m, N, N·m).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pinocchio as pin
else:
    from ._lazy import pinocchio as pin

from .model import ThumbModel, body_placements, dof_axes, pinocchio_q
from .records import fast_init


@fast_init
@dataclass(frozen=True)
class AppliedLoad:
    """The external load in the world (trapezium) frame at a posture.

    Attributes:
        body: Body index it acts on.
        point: Application point [m].
        force: Force on the thumb [N].
    """

    body: int
    point: np.ndarray
    force: np.ndarray


def load_moments(thumb: ThumbModel, applied: AppliedLoad, placements) -> np.ndarray:
    """Moments [N·m] (n_dof,) of the load about the equilibrium axes (``thumb.dof_names``)."""
    pts, dirs = dof_axes(thumb, placements)
    out = np.zeros(len(thumb.dof_names))
    for j in range(len(thumb.dof_names)):
        if applied.body >= thumb.dof_body(j):
            out[j] = np.cross(applied.point - pts[j], applied.force) @ dirs[j]
    return out


def load_moments_jacobian(thumb: ThumbModel, q: np.ndarray, applied: AppliedLoad) -> np.ndarray:
    """The same moments as ``J(q)^T F`` with Pinocchio's Jacobian of the load point (a
    spherical CMC's three columns, local angular velocities, are turned to trapezium axes)."""
    model = thumb.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pinocchio_q(thumb, q))
    jid = applied.body
    jac = pin.getJointJacobian(model, data, jid, pin.LOCAL_WORLD_ALIGNED)
    lever = applied.point - data.oMi[jid].translation
    jac_point = jac[:3] - pin.skew(lever) @ jac[3:]
    tau = jac_point.T @ applied.force
    return local_to_dof(thumb, data.oMi[1].rotation, tau)


def local_to_dof(thumb: ThumbModel, cmc_rotation: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Pinocchio generalized forces -> our DOF moments: a spherical joint's three entries are
    moments about its local axes; turn them to the trapezium axes."""
    tau = np.array(tau, dtype=float)
    if thumb.spherical:
        tau[:3] = cmc_rotation @ tau[:3]
    return tau


def rnea_transmitted_wrenches(
    thumb: ThumbModel, q: np.ndarray, point_forces: list[tuple[int, np.ndarray, np.ndarray]]
) -> tuple[np.ndarray, list[pin.Force]]:
    """RNEA at rest with point forces applied as external forces.

    Args:
        thumb: Model.
        q: Posture [rad].
        point_forces: (body index, world point [m], world force [N]) triples.

    Returns:
        The joint torques [N·m] (5,) RNEA needs (zero when the forces balance about every
        hinge), and per joint i the spatial force the parent exerts on the subtree of i,
        in the world frame, about the world origin.
    """
    model = thumb.model
    data = model.createData()
    placements = body_placements(thumb, q)
    fext = pin.StdVec_Force()
    for _ in range(model.njoints):
        fext.append(pin.Force.Zero())
    for k, p, f in point_forces:
        if k == 0:
            continue  # forces on the fixed trapezium do not enter the chain
        fext[k] = fext[k] + placements[k].actInv(pin.Force(f, np.cross(p, f)))
    zero = np.zeros(model.nv)
    tau = local_to_dof(
        thumb,
        placements[1].rotation,
        pin.rnea(model, data, pinocchio_q(thumb, q), zero, zero, fext),
    )
    # rnea fills data.f in the local joint frames (it does not update data.oMi)
    wrenches = [placements[i].act(data.f[i]) for i in range(model.njoints)]
    return tau, wrenches
