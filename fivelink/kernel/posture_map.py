"""The kernel's outputs and its geometry input as typed objects: the one seam between the core
and the flat vectors of the compiled kernel.

Only :mod:`fivelink.kernel` knows where a number sits in a vector. Everything above reads
named fields of a :class:`PostureMap` (views into the kernel's output vector, one posture or a
batch: leading axes are samples) and edits a :class:`Geometry` (views into the geometry vector
``p``). :func:`scaled_equilibrium` is the one place where the solver's units (mm, N, N·mm) are
made from SI moment arms and load moments; the C kernel takes the same two factors from the
generated ``fl_config.h`` (:mod:`.build`). :meth:`ReactionMaps.apply` is the one place where
the reaction maps meet muscle forces in Python (the C batch applies them in ``solve_sample``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..spec import N_ANGLES
from ..units import MM, N_MM
from .layout import CENTRE_AT, JOINTS_AT, LOAD_AT, POINTS_AT, SURFACES_AT, Layout

#: The solver's length unit in the kernel's [m] (moment arms R [mm] = R [m] / M_PER_MM).
M_PER_MM = MM
#: The solver's moment unit in the kernel's [N·m] (d [N·mm] = -tau [N·m] / NM_PER_NMM).
NM_PER_NMM = N_MM


class Equilibrium(NamedTuple):
    """Joint-moment balance ``R @ f == d`` in the solver's units."""

    R: np.ndarray  # (..., n_dof, m) [mm]
    d: np.ndarray  # (..., n_dof) [N·mm], = -tau


def scaled_equilibrium(R_m: np.ndarray, tau_nm: np.ndarray) -> Equilibrium:  # noqa: N803
    """The equilibrium in the solver's units from moment arms R [m] (..., n_dof, m) and load
    moments tau [N·m] (..., n_dof): R [mm] and d = -tau [N·mm]. The only conversion of its
    kind in Python (``fl_kernel.c`` divides by the same two generated constants)."""
    return Equilibrium(R_m / M_PER_MM, -tau_nm / NM_PER_NMM)


def joint_frames(raw: np.ndarray) -> np.ndarray:
    """The joint frames (..., 3, 3, 3), columns x y z, of the kernel's (..., 27) block."""
    return raw.reshape(*raw.shape[:-1], 3, 3, 3).swapaxes(-1, -2)


class ReactionMaps(NamedTuple):
    """Joint reactions linear in the muscle forces f [N] and the load magnitude [N]:
    F = A f + b |load| [N], M = C f + d |load| [N·m], per surface (cmc, mp, ip) x (x, y, z)
    in the trapezium frame (rows of A, C: 9 = 3 surfaces x 3 components)."""

    force_map: np.ndarray  # (..., 9, m) [N/N]
    force_load: np.ndarray  # (..., 9) [N/N]
    moment_map: np.ndarray  # (..., 9, m) [N·m/N]
    moment_load: np.ndarray  # (..., 9) [N·m/N]

    def apply(self, forces: np.ndarray, load_n) -> tuple[np.ndarray, np.ndarray]:
        """(reaction forces (..., 3, 3) [N], moments (..., 3, 3) [N·m]) at muscle forces
        (..., m) [N] and load magnitudes (scalar or (...,)) [N]."""
        forces = np.asarray(forces, dtype=float)
        load = np.asarray(load_n, dtype=float)
        if forces.ndim == 1:
            f = self.force_map @ forces + self.force_load * load
            mo = self.moment_map @ forces + self.moment_load * load
        else:
            f = np.einsum("...ij,...j->...i", self.force_map, forces)
            mo = np.einsum("...ij,...j->...i", self.moment_map, forces)
            f = f + self.force_load * load[..., None]
            mo = mo + self.moment_load * load[..., None]
        return f.reshape(*f.shape[:-1], 3, 3), mo.reshape(*mo.shape[:-1], 3, 3)


class PostureMap:
    """The kernel's outputs at one posture (or a batch: leading axes are samples), SI, as
    named views into its flat output vector ``vector``.

    Attributes (all read from ``vector``):
        lengths: Tendon lengths (..., m) [m].
        moment_arms: (..., m, n_dof) [m], row = muscle; positive flexes/abducts.
        margins: Block validity margins (..., n_blocks), > 0 where the geometry is valid.
        tau_per_n: Load moments per newton of load (..., n_dof) [N·m/N].
        reaction_maps: :class:`ReactionMaps`.
        surface_centres: (..., 3, 3) [m], rows cmc, mp, ip.
        surface_frames: (..., 3, 3, 3): per surface the joint frame, columns x, y, z.
        axis_points, axis_directions: The DOF axes (..., n_dof, 3) [m, unit].
        load_point, load_direction: The load in the world (..., 3) [m, unit].
    """

    __slots__ = ("layout", "vector")

    def __init__(self, layout: Layout, vector: np.ndarray) -> None:
        self.layout = layout
        self.vector = vector

    def _get(self, name: str) -> np.ndarray:
        return self.layout.block(self.vector, name)

    def __len__(self) -> int:
        return self.vector.shape[0] if self.vector.ndim == 2 else 1

    def __getitem__(self, k) -> PostureMap:
        """Sample(s) ``k`` of a batch."""
        return PostureMap(self.layout, self.vector[k])

    @property
    def lengths(self) -> np.ndarray:
        return self._get("length")

    @property
    def moment_arms(self) -> np.ndarray:
        return self._get("moment_arm")

    @property
    def arms_by_dof(self) -> np.ndarray:
        """:attr:`moment_arms` as rows of DOFs (..., n_dof, m) [m] (the kernel's order: a
        view without a transpose; the problem's R)."""
        return self.layout.stored(self.vector, "moment_arm")

    @property
    def margins(self) -> np.ndarray:
        return self._get("margin")

    @property
    def tau_per_n(self) -> np.ndarray:
        return self._get("tau_per_n")

    @property
    def reaction_maps(self) -> ReactionMaps:
        return ReactionMaps(
            self._get("reaction_force_map"),
            self._get("reaction_force_load"),
            self._get("reaction_moment_map"),
            self._get("reaction_moment_load"),
        )

    @property
    def surface_centres(self) -> np.ndarray:
        c = self._get("surface_centre")
        return c.reshape(*c.shape[:-1], 3, 3)

    @property
    def surface_frames(self) -> np.ndarray:
        return joint_frames(self.raw_frames)

    @property
    def raw_frames(self) -> np.ndarray:
        """The surface frames as the kernel stores them (..., 27): per surface, x y z rows."""
        return self._get("surface_frame")

    @property
    def axis_points(self) -> np.ndarray:
        a = self._get("axis_point")
        return a.reshape(*a.shape[:-1], -1, 3)

    @property
    def axis_directions(self) -> np.ndarray:
        a = self._get("axis_direction")
        return a.reshape(*a.shape[:-1], -1, 3)

    @property
    def load_point(self) -> np.ndarray:
        return self._get("load_point")

    @property
    def load_direction(self) -> np.ndarray:
        return self._get("load_direction")

    def valid(self) -> np.ndarray | bool:
        """Every block's geometry valid (per sample for a batch)."""
        return np.all(self.margins > 0.0, axis=-1)

    def tau(self, load_n) -> np.ndarray:
        """Load moments (..., n_dof) [N·m] at load magnitudes (scalar or (...,)) [N]."""
        load = np.asarray(load_n, dtype=float)
        return (load[..., None] if load.ndim else load) * self.tau_per_n

    def equilibrium(self, load_n) -> Equilibrium:
        """R [mm] (..., n_dof, m) and d [N·mm] (..., n_dof) under load magnitudes [N]: the
        one place where the scaled units are made from kernel outputs."""
        return scaled_equilibrium(self.arms_by_dof, self.tau(load_n))


class Geometry:
    """The kernel's geometry vector ``p`` (P,) or per sample (N, P), with named views that
    may be written in place: the hinge axes, the load on its body, the joint surfaces and the
    tendons' control points (all in their bodies' reference coordinates [m, unit vectors])."""

    __slots__ = ("layout", "vector")

    def __init__(self, layout: Layout, vector: np.ndarray) -> None:
        vector = np.asarray(vector, dtype=float)
        if vector.shape[-1:] != (layout.n_params,) or vector.ndim > 2:
            from ..exceptions import InvalidValue

            raise InvalidValue(
                f"geometry must have shape ({layout.n_params},) or (N, {layout.n_params}), "
                f"got {vector.shape}"
            )
        self.layout = layout
        self.vector = vector

    def _block(self, at: int, count: int, width: int) -> np.ndarray:
        v = self.vector[..., at : at + count * width]
        return v.reshape(*v.shape[:-1], count, width)

    @property
    def joint_points(self) -> np.ndarray:
        """Hinge axis points (..., N_ANGLES, 3) [m]."""
        return self._block(JOINTS_AT, N_ANGLES, 6)[..., :3]

    @property
    def joint_directions(self) -> np.ndarray:
        """Hinge axis unit directions (..., N_ANGLES, 3)."""
        return self._block(JOINTS_AT, N_ANGLES, 6)[..., 3:]

    @property
    def cmc_centre(self) -> np.ndarray:
        """A spherical CMC's centre (..., 3) [m] (zeros for hinges)."""
        return self.vector[..., CENTRE_AT : CENTRE_AT + 3]

    @property
    def load_point(self) -> np.ndarray:
        """The load's point on its body (..., 3) [m]."""
        return self.vector[..., LOAD_AT : LOAD_AT + 3]

    @property
    def load_direction(self) -> np.ndarray:
        """The load's unit direction in its body's reference coordinates (..., 3)."""
        return self.vector[..., LOAD_AT + 3 : LOAD_AT + 6]

    @property
    def surface_centres(self) -> np.ndarray:
        """Joint surface centres (..., 3, 3) [m]."""
        return self._block(SURFACES_AT, 3, 6)[..., :3]

    @property
    def control_points(self) -> np.ndarray:
        """Every tendon's control points (..., n_points, 3) [m], tendon by tendon in their
        files' order."""
        n = sum(1 for ns in self.layout.nodes for nd in ns if nd.param >= 0)
        return self._block(POINTS_AT, n, 3)

    def tile(self, n: int) -> Geometry:
        """n copies (n, P) of a single geometry, to edit per sample."""
        return Geometry(self.layout, np.tile(self.vector, (n, 1)))

    def copy(self) -> Geometry:
        return Geometry(self.layout, self.vector.copy())

    def with_load_direction(self, direction: np.ndarray) -> Geometry:
        """A copy with the load's direction (3,) or per sample (N, 3) (N rows from one)."""
        direction = np.asarray(direction, dtype=float)
        g = (
            self.tile(direction.shape[0])
            if direction.ndim == 2 and self.vector.ndim == 1
            else self.copy()
        )
        g.load_direction[...] = direction
        return g

    def with_axis(self, j: int, point: np.ndarray, direction: np.ndarray) -> Geometry:
        """A copy with hinge ``j``'s axis point [m] and unit direction replaced."""
        g = self.copy()
        g.joint_points[..., j, :] = point
        g.joint_directions[..., j, :] = direction
        return g


__all__ = [
    "M_PER_MM",
    "NM_PER_NMM",
    "Equilibrium",
    "Geometry",
    "PostureMap",
    "ReactionMaps",
    "scaled_equilibrium",
]
