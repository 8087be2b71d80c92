r"""Tendon paths: lengths and moment arms of the muscle-tendon units in any posture.

Two independent routes to the moment arm of muscle i about hinge j:

* **virtual work**: :math:`r_{ij} = -\partial L_i / \partial q_j`, by automatic
  differentiation (CasADi) of the path length through the paper's kinematics (eq. 1-4:
  the product of rotations about the five reference axes);
* **geometry**: :math:`r_{ij} = \sum_k ((p_k - a_j) \times f_k) \cdot u_j` over the control
  points k distal of hinge j, with the hinge axis (point :math:`a_j`, direction
  :math:`u_j`) and the points placed by Pinocchio, and :math:`f_k = -\partial L/\partial p_k`
  the force per unit tension the tendon exerts on point k (for a straight segment, the unit
  vector along it: the line of action where it crosses the hinge).

A positive moment arm means tension flexes (F/E hinges) or abducts (Ab/Ad hinges).
Inside: metres and radians; :func:`moment_arm_table_mm` gives mm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from . import blocks
from .exceptions import PathGeometryError
from .model import ThumbModel, body_placements, check_q, dof_axes, point_in_world
from .spec import JOINT_NAMES, Block, Tendon
from .units import DEG, MM

_AXIS_LEVER = 10.0 * MM  #: second axis node of a B block sits this far along the axis


def _rodrigues(u: np.ndarray, angle: ca.SX) -> ca.SX:
    k = ca.SX(np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]))
    return ca.SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * (k @ k)


def _skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]), ca.horzcat(-v[1], v[0], 0)
    )


def _exp_so3(w: ca.SX) -> ca.SX:
    """exp([w]) to second order: exact value and first derivative at w = 0, which is all the
    moment arms (derivatives at 0) use."""
    k = _skew(w)
    return ca.SX.eye(3) + k + 0.5 * (k @ k)


def poe_transforms(
    thumb: ThumbModel, q: ca.SX, delta: ca.SX | None = None
) -> list[tuple[ca.SX, ca.SX]]:
    """Rotation and translation (R_k, t_k) of each body k (``thumb.bodies`` order), such that
    a point with reference-posture coordinates p is at R_k p + t_k: the paper's concatenated
    rotations about arbitrary axes (eq. 2-4), written as a product of exponentials.

    ``delta`` (one entry per equilibrium DOF, evaluated at 0) is a virtual displacement: a
    hinge turns by q_j + delta_j; a spherical CMC turns further by the world rotation vector
    delta[0:3] about its centre. Moment arms are -dL/d(delta) at delta = 0.
    """
    skel = thumb.skeleton
    n = len(thumb.dof_names)
    delta = ca.SX.zeros(n) if delta is None else delta
    rot, trans = ca.SX.eye(3), ca.SX.zeros(3)
    out = [(rot, trans)]
    if thumb.spherical:
        assert skel.cmc_centre is not None  # a spherical CMC has a centre
        c = ca.SX(skel.cmc_centre)
        rot = (
            _exp_so3(delta[0:3])
            @ _rodrigues(skel.joints[0].direction, q[0])
            @ _rodrigues(skel.joints[1].direction, q[1])
        )
        trans = c - rot @ c
        out.append((rot, trans))
        hinges = [(skel.joints[k], q[k] + delta[k + 1]) for k in range(2, 5)]
    else:
        hinges = [(skel.joints[k], q[k] + delta[k]) for k in range(5)]
    for joint, angle in hinges:
        rk = _rodrigues(joint.direction, angle)
        tk = ca.SX(joint.point) - rk @ ca.SX(joint.point)
        rot, trans = rot @ rk, rot @ tk + trans
        out.append((rot, trans))
    return out


@dataclass(frozen=True)
class _Node:
    name: str
    body: str
    position: np.ndarray  # reference posture [m]


def _tendon_nodes(thumb: ThumbModel, tendon: Tendon) -> list[_Node]:
    """The points a tendon's length depends on: its control points and, for each B block,
    two points on that block's hinge axis (fixed in the hinge's parent body)."""
    nodes = [_Node(p.name, p.body, p.position) for p in tendon.points]
    for b in tendon.blocks:
        if b.kind == "B":
            assert b.joint is not None  # io checks that a B block names its hinge
            j = thumb.skeleton.joint(b.joint)
            nodes.append(_Node(f"axis:{b.joint}", j.parent, j.point))
            nodes.append(_Node(f"axis:{b.joint}+u", j.parent, j.point + _AXIS_LEVER * j.direction))
    return nodes


def _block_label(tendon: Tendon, i: int, b: Block) -> str:
    where = f" over {b.joint}" if b.joint else ""
    return f"{tendon.name} block {i + 1} ({b.kind}{where}, {b.points[0]} -> {b.points[-1]})"


def tendon_length(tendon: Tendon, pos: dict[str, ca.SX]) -> tuple[ca.SX, list[ca.SX]]:
    """Length of a tendon and one validity margin per block, from its nodes' positions."""
    total, margins = ca.SX(0.0), []
    for b in tendon.blocks:
        if b.kind == "A":
            length, margin = blocks.length_a([pos[p] for p in b.points])
        elif b.kind == "E":
            length, margin = blocks.length_e(pos[b.points[0]], pos[b.points[1]])
        elif b.kind == "B":
            length, margin = blocks.length_b(
                pos[str(b.before)],
                pos[b.points[0]],
                pos[b.points[1]],
                pos[str(b.after)],
                pos[f"axis:{b.joint}"],
                pos[f"axis:{b.joint}+u"],
            )
        else:  # "F"
            length, margin = blocks.length_f(
                pos[str(b.before)], pos[b.points[0]], pos[b.points[1]], pos[str(b.after)]
            )
        total = total + length
        margins.append(margin)
    return total, margins


@dataclass(frozen=True)
class PathModel:
    """Compiled tendon paths of a thumb model: call the functions below with it.

    Attributes:
        thumb: The kinematic model.
        tendons: The muscle-tendon units, in row order.
        names: Their names.
        margin_labels: One label per building block (its validity margin).
    """

    thumb: ThumbModel
    tendons: tuple[Tendon, ...]
    names: tuple[str, ...]
    margin_labels: tuple[str, ...]
    f_q: ca.Function = field(repr=False)  # q -> (L, R, margins)
    f_nodes: tuple[ca.Function, ...] = field(repr=False)  # nodes -> (L, dL/dnodes)
    nodes: tuple[tuple[_Node, ...], ...] = field(repr=False)
    _maps: dict = field(default_factory=dict, repr=False, compare=False)

    def batch_function(self, n: int) -> ca.Function:
        """``f_q`` mapped over n postures, on two threads (memoised)."""
        if n not in self._maps:
            self._maps[n] = self.f_q.map(n, "thread", 2)
        return self._maps[n]


def compile_paths(thumb: ThumbModel, tendons: Sequence[Tendon]) -> PathModel:
    """Build the CasADi length and moment-arm functions of ``tendons`` on ``thumb``."""
    q = ca.SX.sym("q", len(JOINT_NAMES))
    delta = ca.SX.sym("delta", len(thumb.dof_names))
    transforms = poe_transforms(thumb, q, delta)
    lengths, margins, f_nodes, all_nodes = [], [], [], []
    labels: list[str] = []
    for tendon in tendons:
        nodes = _tendon_nodes(thumb, tendon)
        pos_q = {}
        for nd in nodes:
            rot, trans = transforms[thumb.body_index(nd.body)]
            pos_q[nd.name] = rot @ ca.SX(nd.position) + trans
        length, block_margins = tendon_length(tendon, pos_q)
        lengths.append(length)
        margins.extend(block_margins)
        labels.extend(_block_label(tendon, i, b) for i, b in enumerate(tendon.blocks))
        # The same length as a function of the node positions themselves.
        sym = ca.SX.sym(f"{tendon.name}_nodes", 3 * len(nodes))
        pos_p = {nd.name: sym[3 * i : 3 * i + 3] for i, nd in enumerate(nodes)}
        length_p, _ = tendon_length(tendon, pos_p)
        f_nodes.append(
            ca.Function(f"{tendon.name}_nodes", [sym], [length_p, ca.gradient(length_p, sym)])
        )
        all_nodes.append(tuple(nodes))
    lvec = ca.vertcat(*lengths)
    outputs = [lvec, -ca.jacobian(lvec, delta), ca.vertcat(*margins)]
    outputs = ca.substitute(outputs, [delta], [ca.SX.zeros(delta.shape[0])])
    f_q = ca.Function(
        "tendon_paths",
        [q],
        outputs,
        ["q"],
        ["length", "moment_arm", "margin"],
    )
    return PathModel(
        thumb=thumb,
        tendons=tuple(tendons),
        names=tuple(t.name for t in tendons),
        margin_labels=tuple(labels),
        f_q=f_q,
        f_nodes=tuple(f_nodes),
        nodes=tuple(all_nodes),
    )


def _check_margins(pm: PathModel, margins: np.ndarray, q: np.ndarray) -> None:
    bad = np.argwhere(~(margins > 0.0))
    if bad.size:
        row, k = (int(v) for v in bad[0]) if margins.ndim == 2 else (0, int(bad[0][0]))
        qq = np.atleast_2d(q)[row]
        angles = ", ".join(f"{j}={a / DEG:.1f}" for j, a in zip(JOINT_NAMES, qq, strict=True))
        raise PathGeometryError(
            f"{pm.margin_labels[k]} has no valid geometry at {angles} deg "
            "(B: the Landsmeer arc no longer fits; F: a tangent is 75 deg or more from the chord;"
            " A/E: a zero-length segment)"
        )


def lengths_and_moment_arms(
    pm: PathModel, q: np.ndarray, *, allow_out_of_range: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Tendon lengths [m] (m,) and moment arms [m] (m, n_dof) at one posture, by virtual
    work (n_dof = 5 for the five-hinge thumb; columns ``pm.thumb.dof_names``).

    Args:
        pm: Compiled paths.
        q: Joint angles [rad], ``JOINT_NAMES`` order.
        allow_out_of_range: Accept angles outside the joint ranges.
    """
    q = np.asarray(q, dtype=float)
    check_q(pm.thumb.skeleton, q, allow_out_of_range=allow_out_of_range)
    length, arm, margin = pm.f_q(q)
    margin = np.asarray(margin).ravel()
    _check_margins(pm, margin, q)
    return np.asarray(length).ravel(), np.asarray(arm)


def moment_arms_batch(
    pm: PathModel, qs: np.ndarray, *, allow_out_of_range: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (N, m) [m] and moment arms (N, m, 5) [m] of N postures ``qs`` (N, 5) [rad] at
    once (two threads)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    check_q(pm.thumb.skeleton, qs, allow_out_of_range=allow_out_of_range)
    n = qs.shape[0]
    length, arm, margin = pm.batch_function(n)(qs.T)
    margin = np.asarray(margin).T
    _check_margins(pm, margin, qs)
    m = len(pm.names)
    arms = np.asarray(arm).reshape(m, n, len(pm.thumb.dof_names)).transpose(1, 0, 2)
    return np.asarray(length).T, arms


@dataclass(frozen=True)
class NodeForces:
    """Forces one tendon exerts, per newton of tension, on the points its path depends on.

    Attributes:
        body: Body index of each node (0 = trapezium).
        points: World positions (n, 3) [m].
        forces: Forces per unit tension (n, 3) [N/N]; they sum to zero over the whole path.
        length: Path length [m].
    """

    body: np.ndarray
    points: np.ndarray
    forces: np.ndarray
    length: float


def node_forces(pm: PathModel, q: np.ndarray, placements=None) -> list[NodeForces]:
    """Per tendon, the forces per unit tension on its nodes, placed by Pinocchio.

    ``placements`` (from :func:`~fivelink.model.body_placements`) may be passed to reuse a
    forward-kinematics pass.
    """
    placements = placements if placements is not None else body_placements(pm.thumb, q)
    out = []
    for f, nodes in zip(pm.f_nodes, pm.nodes, strict=True):
        pts = np.array([point_in_world(pm.thumb, placements, nd.body, nd.position) for nd in nodes])
        length, grad = f(pts.ravel())
        out.append(
            NodeForces(
                body=np.array([pm.thumb.body_index(nd.body) for nd in nodes]),
                points=pts,
                forces=-np.asarray(grad).reshape(-1, 3),
                length=float(length),
            )
        )
    return out


def moment_arms_geometric(pm: PathModel, q: np.ndarray) -> np.ndarray:
    r"""Moment arms [m] (m, 5) from geometry: :math:`\sum_k ((p_k - a_j)\times f_k)\cdot u_j`
    over the nodes distal of each hinge, with axes and points placed by Pinocchio."""
    placements = body_placements(pm.thumb, q)
    axis_pts, axis_dirs = dof_axes(pm.thumb, placements)
    n = len(pm.thumb.dof_names)
    out = np.zeros((len(pm.names), n))
    for i, nf in enumerate(node_forces(pm, q, placements)):
        for j in range(n):
            distal = nf.body >= pm.thumb.dof_body(j)
            moments = np.cross(nf.points[distal] - axis_pts[j], nf.forces[distal])
            out[i, j] = moments.sum(axis=0) @ axis_dirs[j]
    return out
