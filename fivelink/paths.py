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

A path is a chain of building blocks (:mod:`fivelink.blocks`): the paper's A (straight), B
(Landsmeer III over a hinge), E (dorsal arc) and F (quartic arc), and W, a tendon held on one
side of a wrapping cylinder fixed in a bone (tangent lines and a helical arc; straight when the
line clears the cylinder), with the cylinder's axis points as nodes so that both routes
below see the forces a wrap exerts on its bone.

A positive moment arm means tension flexes (F/E hinges) or abducts (Ab/Ad hinges).
The virtual-work route runs in the fast kernel (:mod:`fivelink.kernel`); the geometric one
(:func:`moment_arms_geometric`) is the independent cross-check. Inside: metres and radians.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import casadi as ca
else:
    from ._lazy import casadi as ca
import numpy as np

from .blocks import BLOCK_KINDS, tendon_length, tendon_nodes
from .exceptions import InvalidValue, PathGeometryError
from .model import ThumbModel, body_placements, check_q, dof_axes, point_in_world
from .spec import JOINT_NAMES, Block, Load, Tendon
from .units import DEG


@dataclass(frozen=True)
class _Node:
    name: str
    body: str
    position: np.ndarray  # reference posture [m]


def _tendon_nodes(thumb: ThumbModel, tendon: Tendon) -> list[_Node]:
    """The points a tendon's length depends on (:func:`~fivelink.blocks.tendon_nodes`) at
    their reference positions."""
    skel = thumb.skeleton
    return [_Node(n.name, n.body, n.position(skel, tendon)) for n in tendon_nodes(skel, tendon)]


def _block_label(tendon: Tendon, i: int, b: Block) -> str:
    where = f" over {b.joint}" if b.joint else ""
    return f"{tendon.name} block {i + 1} ({b.kind}{where}, {b.points[0]} -> {b.points[-1]})"


@dataclass(frozen=True)
class PathModel:
    """A thumb model with its tendons, ready for the functions below.

    The fast kernel (:mod:`fivelink.kernel`: lengths, moment arms, load moments and reaction
    maps as one compiled function of the posture, geometry an input) is found or built on
    first use and shared by every model of the same structure; the CasADi functions of the
    node forces (the geometric cross-check and the 3D view) are built on first use too.

    Attributes:
        thumb: The kinematic model.
        tendons: The muscle-tendon units, in column order.
        names: Their names.
        margin_labels: One label per building block (its validity margin).
    """

    thumb: ThumbModel
    tendons: tuple[Tendon, ...]
    names: tuple[str, ...]
    margin_labels: tuple[str, ...]

    @cached_property
    def engine(self):
        """The kernel :class:`~fivelink.kernel.engine.Engine` of this model's structure."""
        from .kernel.engine import engine_for

        return engine_for(self.thumb, self.tendons)

    def geometry(self, load: Load | None = None) -> np.ndarray:
        """The kernel's geometry vector of this model (and of ``load``) [m] (a new array)."""
        return self._packed(load).copy()

    def _packed(self, load: Load | None) -> np.ndarray:
        """The geometry vector of ``load`` (read-only, packed once per load object: a
        frozen :class:`~fivelink.spec.Load` and this frozen model fix it)."""
        from .kernel.layout import pack_geometry

        cache = self._geometry_cache
        hit = cache.get(id(load))
        if hit is not None and hit[0] is load:
            return hit[1]
        p = pack_geometry(self.thumb, self.tendons, load)
        p.flags.writeable = False
        if len(cache) >= 64:
            cache.clear()
        cache[id(load)] = (load, p)  # the entry holds the load: its id is not reused
        return p

    @cached_property
    def _force_models(self) -> dict:
        """Force settings key -> :class:`~fivelink.forces.ForceModel` (built once each)."""
        return {}

    @cached_property
    def _provenance(self) -> dict:
        """Where this model came from (:func:`fivelink.problem.paths_provenance`, made once):
        skeleton name, file and MP order, tendon files."""
        from .version import __version__

        skel = self.thumb.skeleton
        return {
            "fivelink_version": __version__,
            "model": skel.name,
            "model_file": skel.path,
            "mp_axis_order": skel.mp_axis_order,
            "cmc_type": skel.cmc_type,
            "tendons": list(self.names),
            "tendon_files": [t.path for t in self.tendons],
        }

    @cached_property
    def _problem_columns(self) -> dict:
        """Force settings key -> the problem's columns (:func:`fivelink.problem.problem_at`)."""
        return {}

    @cached_property
    def _kernel_solvers(self) -> dict:
        """(force settings key, load id) -> (load, the batch kernel's solver), made once each
        (:func:`fivelink.study.solve_posture`)."""
        return {}

    @cached_property
    def _geometry_cache(self) -> dict[int, tuple[Load | None, np.ndarray]]:
        return {}

    def geometry_template(self, load: Load | None = None):
        """:meth:`geometry` with named views
        (:class:`~fivelink.kernel.posture_map.Geometry`: axes, load, control points), to edit
        into per-sample geometries."""
        return self.engine.geometry(self.geometry(load))

    @cached_property
    def _geometry0(self) -> np.ndarray:
        return self._packed(None)

    @cached_property
    def nodes(self) -> tuple[tuple[_Node, ...], ...]:
        """Per tendon, the points its length depends on."""
        return tuple(tuple(_tendon_nodes(self.thumb, t)) for t in self.tendons)

    @cached_property
    def f_nodes(self) -> tuple[ca.Function, ...]:
        """Per tendon: node positions (3 k,) [m] -> (length, dL/dnodes)."""
        out = []
        for tendon, nodes in zip(self.tendons, self.nodes, strict=True):
            sym = ca.SX.sym(f"{tendon.name}_nodes", 3 * len(nodes))
            pos = {nd.name: sym[3 * i : 3 * i + 3] for i, nd in enumerate(nodes)}
            length, _ = tendon_length(tendon, pos)
            out.append(
                ca.Function(f"{tendon.name}_nodes", [sym], [length, ca.gradient(length, sym)])
            )
        return tuple(out)


def compile_paths(thumb: ThumbModel, tendons: Sequence[Tendon]) -> PathModel:
    """The paths of ``tendons`` on ``thumb`` (names must be unique; the kernel is built or
    loaded from the compile cache on first use)."""
    names = [t.name for t in tendons]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InvalidValue(f"muscle names must be unique; repeated: {', '.join(dup)}")
    labels = [_block_label(t, i, b) for t in tendons for i, b in enumerate(t.blocks)]
    return PathModel(
        thumb=thumb, tendons=tuple(tendons), names=tuple(names), margin_labels=tuple(labels)
    )


def check_margins(pm: PathModel, margins: np.ndarray, q: np.ndarray) -> None:
    if np.all(margins > 0.0):
        return
    bad = np.argwhere(~(margins > 0.0))
    if bad.size:
        row, k = (int(v) for v in bad[0]) if margins.ndim == 2 else (0, int(bad[0][0]))
        qq = np.atleast_2d(q)[row]
        angles = ", ".join(f"{j}={a / DEG:.1f}" for j, a in zip(JOINT_NAMES, qq, strict=True))
        raise PathGeometryError(
            f"{pm.margin_labels[k]} has no valid geometry at {angles} deg ("
            # the kinds by letter
            + "; ".join(f"{x}: {BLOCK_KINDS[x].invalid}" for x in sorted(BLOCK_KINDS))
            + ")"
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
    out = pm.engine.evaluate(q, pm._geometry0)
    check_margins(pm, out.margins, q)
    return out.lengths.copy(), out.moment_arms.copy()


def moment_arms_batch(
    pm: PathModel, qs: np.ndarray, *, allow_out_of_range: bool = False, threads: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (N, m) [m] and moment arms (N, m, n_dof) [m] of N postures ``qs`` (N, 5)
    [rad] at once (compiled, on all cores unless ``threads`` says otherwise)."""
    qs = np.atleast_2d(np.asarray(qs, dtype=float))
    check_q(pm.thumb.skeleton, qs, allow_out_of_range=allow_out_of_range)
    out = pm.engine.evaluate_batch(qs, pm._geometry0, threads=threads)
    check_margins(pm, out.margins, qs)
    return out.lengths.copy(), out.moment_arms.copy()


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
