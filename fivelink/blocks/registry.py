"""The block-kind registry: each kind is one module of this package that calls
:func:`register` with its :class:`BlockKind`; the tendon files' alphabet, the reading and
checking of a block (``io.tendons``, ``spec.check_tendon``), its drawing (``view``), the path
length, the nodes, the kernel's layout (a radius parameter or not), the geometry errors, the
exports (``export.osim``, ``export.lepton``, ``export.mjcf``: how OpenSim and MuJoCo hold the
kind) and the what-if transfers (``io.transfers``, ``whatif``: how a transfer re-routes a
block) read from here.

The exports reach a kind's geometry through small writers they pass in (:class:`WrapOut`,
:class:`LeptonForms`, :class:`MujocoPath`), so this package imports no export module.

This package sits below :mod:`fivelink.spec` (it imports the data objects for type checking
only), so that ``spec`` can ask the registered kinds how to check a block."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

    from ..spec import Block, Tendon


def no_fields(table: Any, defined: set[str]) -> dict[str, Any]:
    """A kind without fields of its own: nothing to read."""
    return {}


def no_check(block: Block, bodies: Mapping[str, str], fail: Callable[[str], Exception]) -> None:
    """A kind without fields of its own: nothing to check."""


def no_join(block: Block, following: Block) -> Block | None:
    """A kind that does not merge with the block after it: keep both."""
    return None


# --------------------------------------------------------------------------- export forms


@dataclass(frozen=True)
class Cylinder:
    """A wrapping cylinder fixed in a bone, the tendon held on one side of it, at the reference
    posture (trapezium frame, [m]).

    Attributes:
        body: The bone it is fixed in.
        centre: (3,) midway between its two axis points.
        axis: (3,) unit: the tendon turns about it in the right-hand sense.
        half_length: Half the distance between its two axis points.
        side: (3,) unit, normal to the axis: the wrapped side (the bisector of the wrap).
        radius: Its radius.
        reach: The tendon's two points' largest distance from ``centre`` along the axis.
    """

    body: str
    centre: np.ndarray
    axis: np.ndarray
    half_length: float
    side: np.ndarray
    radius: float
    reach: float


@dataclass(frozen=True)
class Sphere:
    """A wrapping sphere fixed in a bone (a free obstacle), at the reference posture
    (trapezium frame, [m]): the bone, its centre (3,) and radius."""

    body: str
    centre: np.ndarray
    radius: float


class WrapOut(Protocol):
    """What an export makes of a wrapping surface (its wrap object, its geom)."""

    def cylinder(self, c: Cylinder) -> Any: ...

    def sphere(self, s: Sphere) -> Any: ...


class LeptonForms(Protocol):
    """The Lepton expressions the OpenSim export writes (:mod:`fivelink.export.lepton`): each
    ``(name, definitions)``, or None when it has none small enough."""

    def closed_form(self, tendon: Tendon, k: int, prefix: str) -> tuple[str, list[str]] | None:
        """Block ``k``'s own length function written out (CasADi to Lepton)."""
        ...

    def cylinder(
        self, tendon: Tendon, names: tuple[str, str, str, str], radius: float, prefix: str
    ) -> tuple[str, list[str]] | None:
        """The cylinder wrap (tendon points ``names[:2]``, axis points ``names[2:]``)."""
        ...


class MujocoPath(WrapOut, Protocol):
    """A MuJoCo spatial tendon being written (:mod:`fivelink.export.mjcf`): path items (a
    control point's site, a wrapping geom) joined into branches; a branch behind a pulley of
    divisor d adds its length / d."""

    def site(self, point: str) -> Any: ...

    def branch(self, items: Sequence[Any], divisor: float = 1.0) -> None: ...


@dataclass(frozen=True)
class BlockKind:
    """One building-block kind.

    Attributes:
        kind: Its letter in a tendon's pattern (``A``, ``B``, ...).
        description: What the block is, in a few words.
        length: ``(block, positions, radius) -> (length, margin)`` on CasADi symbols:
            ``positions`` maps node names to their world positions; ``radius`` is the
            block's radius as a kernel parameter (None: its value).
        sample: ``(block, at, dof_names, axis_points, axis_directions) -> points``: world
            points [m] along the block for display (``at(name)``: a control point's world
            position; the equilibrium DOFs' names and their axes' points and unit directions).
        polyline: Runs through two or more points (otherwise exactly two, start and end).
        needs_joint: Names the hinge it crosses (``joint``).
        needs_tangents: Takes its end tangents from the neighbouring points ``before`` and
            ``after``.
        hinge_nodes: Needs two nodes on its hinge's axis (``axis:JOINT``, ``axis:JOINT+u``).
        has_radius: Has a radius (``radius``, a file's ``radius_mm``), a parameter of the
            kernel's geometry vector.
        read_fields: ``(table, defined) -> {field: value}``: the block's fields of its own
            from its tendon-file table (``defined``: the control points' names), with the
            table's errors; read after the shared fields and before the radius.
        check_fields: ``(block, bodies, fail)``: raise ``fail(message)`` unless its fields of
            its own are consistent (``bodies``: control point -> body); checked after the
            shared fields and before the radius.
        invalid: When its margin is not positive, in words (the geometry error says it).
        wrap: ``(tendon, block, out)``: the surface it wraps over, ``out.cylinder(Cylinder)``
            or ``out.sphere(Sphere)`` (returned): OpenSim's WrapCylinder / WrapSphere on its
            segment of a GeometryPath, MuJoCo's wrapping geom. None: it wraps over nothing.
        geometry_path: An OpenSim GeometryPath through its control points (and over its
            ``wrap`` surface) holds it exactly. A muscle with a kind that it does not hold is
            a FunctionBasedPath (``--paths function``) or straight segments through its
            points (``--paths points``, approximate).
        lepton: ``(tendon, k, forms, prefix) -> (name, definitions) | None``: block ``k``'s
            length as an exact Lepton expression of the coordinates for a FunctionBasedPath,
            one of the writer's ``forms`` (:class:`LeptonForms`). None (or a None result):
            a polynomial of the hinges it crosses fitted to its lengths and moment arms.
        mujoco: ``(tendon, block, out)``: its MuJoCo path, written into ``out``
            (:class:`MujocoPath`: sites, wrapping geoms, branches behind pulleys). None: no
            rigid MuJoCo element follows it; weighted straight strands fitted to its moment
            arms stand in for it (approximate, :mod:`fivelink.export.strands`).
        rest_from: ``(block, k) -> block``: the block from its point ``k`` on (0 < k < last),
            where a tendon transfer joins the path inside it. None: a transfer cannot join
            inside it.
        join: ``(block, following) -> block | None``: one block for it and the block after it
            (a transfer's straight lead into the recipient's path), or None to keep both.
    """

    kind: str
    description: str
    length: Callable
    sample: Callable
    polyline: bool = False
    needs_joint: bool = False
    needs_tangents: bool = False
    hinge_nodes: bool = False
    has_radius: bool = False
    read_fields: Callable[[Any, set[str]], dict[str, Any]] = no_fields
    check_fields: Callable[[Block, Mapping[str, str], Callable[[str], Exception]], None] = no_check
    invalid: str = ""
    wrap: Callable[[Tendon, Block, WrapOut], Any] | None = None
    geometry_path: bool = False
    lepton: Callable[[Tendon, int, LeptonForms, str], tuple[str, list[str]] | None] | None = None
    mujoco: Callable[[Tendon, Block, MujocoPath], None] | None = None
    rest_from: Callable[[Block, int], Block] | None = None
    join: Callable[[Block, Block], Block | None] = no_join


#: Block kinds by letter, in registration order (the order ``fivelink.blocks`` imports them:
#: the tendon files' alphabet, as every choice list shows it).
BLOCK_KINDS: dict[str, BlockKind] = {}


def register(kind: BlockKind) -> BlockKind:
    """Add a block kind under its letter."""
    BLOCK_KINDS[kind.kind] = kind
    return kind
