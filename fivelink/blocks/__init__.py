r"""The tendon building blocks A, B, E and F (Thompson & Giurintano; Giurintano et al. 1995),
and the wrapping surfaces W (a cylinder, the tendon held on one side) and S (a sphere, a free
obstacle), as AnyBody's RUHM and OpenSim's WrapCylinder / WrapSphere use.

Each block is a length function of the world positions of a few control points (and, for B,
of two points on the hinge axis). The functions are written once, on CasADi symbols, so that
the same geometry is differentiated two ways: through the kinematics with respect to the
joint angles (virtual work, ``paths``), and with respect to the points themselves (the forces
the tendon exerts on its control points, used for the geometric moment arms and the joint
reactions). Every block also returns a *margin*: positive while its geometry is valid.

Units: any consistent length unit (fivelink passes metres).

Each kind is one module of this package that registers itself (:mod:`.registry`) with all
its rules: its fields and point count (read by :mod:`fivelink.io.tendons`, checked by
:mod:`fivelink.spec`), its length, its drawing (:mod:`fivelink.view`), how the OpenSim and
MuJoCo exports hold it (:mod:`fivelink.export`) and how a tendon transfer re-routes it
(:mod:`fivelink.io.transfers`, :mod:`fivelink.whatif`). Adding a kind is a new module,
imported below, and its tests.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .registry import (
    BLOCK_KINDS,
    BlockKind,
    Cylinder,
    LeptonForms,
    MujocoPath,
    Sphere,
    WrapOut,
    register,
)

# The kinds register on import, in this order: the tendon files' alphabet, as every choice
# list shows it. A new kind is one more module here.
# isort: off
from .a import STRAIGHT, length_a
from .b import length_b, sample_b
from .e import E_LENGTH_RATIO, E_RADIUS_RATIO, length_e, sample_e
from .f import F_MAX_TANGENT_ANGLE, length_f, sample_f
from .w import W_MAX_WRAP, length_w, reference_cylinder, sample_w, wrap_angle
from .s import length_s, sample_s, wrap_angle_sphere

# isort: on

if TYPE_CHECKING:
    import casadi as ca

    from ..spec import Skeleton, Tendon
else:
    from .._lazy import casadi as ca

# --------------------------------------------------------------------------- a tendon's path

#: The second node of a B block sits this far along its hinge axis [m].
AXIS_LEVER = 10e-3


@dataclass(frozen=True)
class TendonNode:
    """A point a tendon's length depends on: one of its control points (``point`` = its index
    in ``tendon.points``), or a point on a B block's hinge axis (``axis_of`` = the joint
    index, ``lever`` 0 or 1: the axis point, or ``AXIS_LEVER`` along the direction).

    Attributes:
        name: The block functions' key (the control point's name, ``axis:JOINT`` or
            ``axis:JOINT+u``).
        body: The body the node is fixed in.
    """

    name: str
    body: str
    point: int = -1
    axis_of: int = -1
    lever: float = 0.0

    def position(self, skeleton: Skeleton, tendon: Tendon) -> np.ndarray:
        """Reference-posture position [m]."""
        if self.axis_of < 0:
            return tendon.points[self.point].position
        j = skeleton.joints[self.axis_of]
        return j.point + AXIS_LEVER * j.direction if self.lever else j.point


def tendon_nodes(skeleton: Skeleton, tendon: Tendon) -> tuple[TendonNode, ...]:
    """The points a tendon's length depends on, in the order every consumer uses (the kernel's
    layout, the node forces): its control points, then per B block two points on that block's
    hinge axis (fixed in the hinge's parent body)."""
    nodes = [TendonNode(p.name, p.body, point=i) for i, p in enumerate(tendon.points)]
    joint_names = [j.name for j in skeleton.joints]  # JOINT_NAMES (this package is below spec)
    for b in tendon.blocks:
        if BLOCK_KINDS[b.kind].hinge_nodes:
            assert b.joint is not None  # spec checks that a B block names its hinge
            j = joint_names.index(b.joint)
            parent = skeleton.joints[j].parent
            nodes.append(TendonNode(f"axis:{b.joint}", parent, axis_of=j, lever=0.0))
            nodes.append(TendonNode(f"axis:{b.joint}+u", parent, axis_of=j, lever=1.0))
    return tuple(nodes)


def tendon_length(
    tendon: Tendon, pos: dict[str, ca.SX], radii: Sequence[ca.SX | None] | None = None
) -> tuple[ca.SX, list[ca.SX]]:
    """Length of a tendon and one validity margin per block, from its nodes' positions
    (``radii``: per block, a symbol for a W or S block's radius instead of its value)."""
    total, margins = ca.SX(0.0), []
    for i, b in enumerate(tendon.blocks):
        given = radii[i] if radii is not None else None
        length, margin = BLOCK_KINDS[b.kind].length(b, pos, given)
        total = total + length
        margins.append(margin)
    return total, margins


__all__ = [
    "AXIS_LEVER",
    "BLOCK_KINDS",
    "E_LENGTH_RATIO",
    "E_RADIUS_RATIO",
    "F_MAX_TANGENT_ANGLE",
    "STRAIGHT",
    "W_MAX_WRAP",
    "BlockKind",
    "Cylinder",
    "LeptonForms",
    "MujocoPath",
    "Sphere",
    "TendonNode",
    "WrapOut",
    "length_a",
    "length_b",
    "length_e",
    "length_f",
    "length_s",
    "length_w",
    "reference_cylinder",
    "register",
    "sample_b",
    "sample_e",
    "sample_f",
    "sample_s",
    "sample_w",
    "tendon_length",
    "tendon_nodes",
    "wrap_angle",
    "wrap_angle_sphere",
]
