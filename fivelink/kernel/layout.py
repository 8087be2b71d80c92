"""Where every geometry parameter and every output sits in the fast kernel's flat vectors.

The kernel is one function of the posture ``q`` (5,) [rad] and a geometry vector ``p`` [m,
unit vectors]: hinge axis points and directions, a spherical CMC's centre, every tendon
control point, the load's point and direction on its body, and the joint surfaces' centres and
normals. The geometry is an input, not a constant, so a moved axis, a changed point or a Monte
Carlo sample never recompiles. What does change the function is the *structure* (CMC type,
which bodies the nodes sit on, the tendons' block patterns, the load's body): its hash keys the
compile cache.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..blocks import BLOCK_KINDS, tendon_nodes
from ..digest import sha256
from ..model import ThumbModel
from ..spec import LOAD_BODIES, N_ANGLES, SURFACE_NAMES, Load, Tendon

#: Bumped whenever the generated function or the C kernel changes meaning.
KERNEL_VERSION = "7"


@dataclass(frozen=True)
class Node:
    """A point a tendon's length depends on: a control point (``param`` = its offset in p),
    or a point on a B block's hinge axis (``axis_of`` = the joint index, ``lever`` 0 or 1)."""

    name: str
    body: int
    param: int = -1
    axis_of: int = -1
    lever: float = 0.0


@dataclass(frozen=True)
class Layout:
    """Offsets into the geometry vector ``p`` and the output vector of one posture.

    Attributes:
        spherical: The CMC is a ball joint (3 moment DOFs) instead of two hinges.
        dof_names: The equilibrium DOFs (rows of the moment-arm matrix).
        bodies: Body names by Pinocchio joint index.
        muscles: Tendon names (columns).
        nodes: Per tendon, its nodes.
        n_blocks: Building blocks in all (one validity margin each).
        radius_at: Per tendon, per block: the offset in p of a W or S block's radius (-1
            for the other kinds).
        load_body: Body index of the load.
        surface_bodies: Per joint surface (cmc, mp, ip): (proximal body, first distal body).
        n_params: Length of ``p``.
        outputs: name -> (offset, shape) in the output vector (column-major blocks).
        n_out: Length of the output vector.
        dof_surfaces: Per equilibrium DOF, the joint surface (index in ``SURFACE_NAMES``)
            whose reaction has no moment about it.
    """

    spherical: bool
    dof_names: tuple[str, ...]
    bodies: tuple[str, ...]
    muscles: tuple[str, ...]
    nodes: tuple[tuple[Node, ...], ...]
    n_blocks: int
    radius_at: tuple[tuple[int, ...], ...]
    load_body: int
    surface_bodies: tuple[tuple[int, int], ...]
    n_params: int
    outputs: dict[str, tuple[int, tuple[int, ...]]]
    n_out: int
    dof_surfaces: tuple[int, ...] = ()

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    @property
    def m(self) -> int:
        return len(self.muscles)

    def key(self, tendons: Sequence[Tendon]) -> str:
        """Hash of everything the compiled function depends on (not the geometry values)."""
        text = repr(
            (
                KERNEL_VERSION,
                self.spherical,
                self.bodies,
                self.load_body,
                self.surface_bodies,
                tuple(
                    (
                        t.pattern,
                        tuple(
                            (b.kind, b.points, b.joint, b.before, b.after, b.axis, b.centre)
                            for b in t.blocks
                        ),
                    )
                    for t in tendons
                ),
                tuple(
                    tuple((n.name, n.body, n.param, n.axis_of, n.lever) for n in ns)
                    for ns in self.nodes
                ),
            )
        )
        return sha256(text.encode()).hexdigest()[:20]

    def view(self, out: np.ndarray, name: str) -> np.ndarray:
        """One output of a flat output vector (or of a batch, rows = samples; a
        :class:`~fivelink.kernel.posture_map.PostureMap` reads its own vector)."""
        return self.block(getattr(out, "vector", out), name)

    def block(self, out: np.ndarray, name: str) -> np.ndarray:
        """:meth:`view` of a flat output vector or batch (an array)."""
        start, stop, shape = self._views[name]
        block = out[..., start:stop]
        if shape is None:
            return block
        return block.reshape(*out.shape[:-1], *shape).swapaxes(-1, -2)

    def stored(self, out: np.ndarray, name: str) -> np.ndarray:
        """One output as the kernel stores it: a 2-D output (a, b) in its memory order
        (..., b, a), the transpose of :meth:`block`'s, without swapping axes."""
        start, stop, shape = self._views[name]
        block = out[..., start:stop]
        return block if shape is None else block.reshape(*out.shape[:-1], *shape)

    @functools.cached_property
    def _views(self) -> dict[str, tuple[int, int, tuple[int, ...] | None]]:
        """name -> (start, stop, stored shape of a 2-D output or None), made once."""
        return {
            name: (off, off + math.prod(shape), shape[::-1] if len(shape) == 2 else None)
            for name, (off, shape) in self.outputs.items()
        }


# offsets of the fixed part of p
JOINTS_AT = 0  # N_ANGLES x (point 3, direction 3)
CENTRE_AT = JOINTS_AT + 6 * N_ANGLES  # spherical CMC centre (3); zeros for hinges
LOAD_AT = CENTRE_AT + 3  # load point (3), direction (3), in its body's reference coordinates
SURFACES_AT = LOAD_AT + 6  # 3 surfaces x (centre 3, normal 3)
POINTS_AT = SURFACES_AT + 6 * len(SURFACE_NAMES)  # then every tendon control point, 3 each,
# then every W and S block's radius


def make_layout(
    thumb: ThumbModel, tendons: Sequence[Tendon], load_body: str = LOAD_BODIES[0]
) -> Layout:
    """The layout of a model's kernel."""
    skel = thumb.skeleton
    nodes, at, n_blocks = [], POINTS_AT, 0
    for t in tendons:
        ns = []
        for tn in tendon_nodes(skel, t):
            body = thumb.body_index(tn.body)
            if tn.axis_of < 0:
                ns.append(Node(tn.name, body, param=at + 3 * tn.point))
            else:
                ns.append(Node(tn.name, body, axis_of=tn.axis_of, lever=tn.lever))
        at += 3 * len(t.points)
        n_blocks += len(t.blocks)
        nodes.append(tuple(ns))
    radius_at = []
    for t in tendons:
        offs = []
        for b in t.blocks:
            has = BLOCK_KINDS[b.kind].has_radius
            offs.append(at if has else -1)
            at += 1 if has else 0
        radius_at.append(tuple(offs))
    m, n = len(tendons), len(thumb.dof_names)
    n_surf = len(SURFACE_NAMES)  # the C kernel's FL_N_SURFACES
    shapes: dict[str, tuple[int, ...]] = {
        "length": (m,),
        "moment_arm": (m, n),  # [m], row = muscle
        "margin": (n_blocks,),
        "tau_per_n": (n,),  # load moment per newton of load [N·m/N]
        "reaction_force_map": (n_surf * 3, m),  # per surface: F = A f + b load [N]
        "reaction_force_load": (n_surf * 3,),
        "reaction_moment_map": (n_surf * 3, m),  # per surface: M = C f + d load [N·m]
        "reaction_moment_load": (n_surf * 3,),
        "surface_centre": (n_surf * 3,),
        "surface_frame": (n_surf * 9,),  # per surface the joint frame, columns x y z
        "axis_point": (n * 3,),
        "axis_direction": (n * 3,),
        "load_point": (3,),
        "load_direction": (3,),
    }
    outputs, off = {}, 0
    for name, shape in shapes.items():
        outputs[name] = (off, shape)
        off += int(np.prod(shape))
    surf = tuple(
        (
            thumb.body_index(skel.surfaces[s].proximal),
            thumb.body_index(skel.surfaces[s].first_distal),
        )
        for s in SURFACE_NAMES
    )
    return Layout(
        spherical=thumb.spherical,
        dof_names=thumb.dof_names,
        bodies=thumb.bodies,
        muscles=tuple(t.name for t in tendons),
        nodes=tuple(nodes),
        n_blocks=n_blocks,
        radius_at=tuple(radius_at),
        load_body=thumb.body_index(load_body),
        surface_bodies=surf,
        n_params=at,
        outputs=outputs,
        n_out=off,
        dof_surfaces=tuple(
            next(k for k, s in enumerate(SURFACE_NAMES) if d in thumb.surface_dofs(s))
            for d in thumb.dof_names
        ),
    )


def pack_geometry(
    thumb: ThumbModel, tendons: Sequence[Tendon], load: Load | None = None
) -> np.ndarray:
    """The geometry vector ``p`` of a model (and of a load; zeros without one) [m]."""
    skel = thumb.skeleton
    parts = []
    for j in skel.joints:
        parts += [j.point, j.direction]
    parts.append(skel.cmc_centre if skel.cmc_centre is not None else np.zeros(3))
    if load is None:
        parts += [np.zeros(3), np.zeros(3)]
    else:
        if load.body not in LOAD_BODIES:
            from ..exceptions import InvalidValue

            raise InvalidValue(
                f"a load on {load.body} is not modelled: the kernel applies the load to "
                f"{', '.join(LOAD_BODIES)} (the pad)"
            )
        parts += [load.point, load.direction]
    for s in SURFACE_NAMES:
        parts += [skel.surfaces[s].centre, skel.surfaces[s].normal]
    for t in tendons:
        parts += [p.position for p in t.points]
    for t in tendons:
        parts += [np.array([b.radius]) for b in t.blocks if BLOCK_KINDS[b.kind].has_radius]
    return np.concatenate(parts).astype(float)
