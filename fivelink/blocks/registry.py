"""The block-kind registry: each kind is one module of this package that calls
:func:`register` with its :class:`BlockKind`; the tendon files' alphabet, the reading and
checking of a block (``io.tendons``, ``spec.check_tendon``), its drawing (``view``), the path
length, the nodes, the kernel's layout (a radius parameter or not) and the geometry errors
read from here.

This package sits below :mod:`fivelink.spec` (it imports the data objects for type checking
only), so that ``spec`` can ask the registered kinds how to check a block."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..spec import Block


def no_fields(table: Any, defined: set[str]) -> dict[str, Any]:
    """A kind without fields of its own: nothing to read."""
    return {}


def no_check(block: Block, bodies: Mapping[str, str], fail: Callable[[str], Exception]) -> None:
    """A kind without fields of its own: nothing to check."""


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


#: Block kinds by letter, in registration order (the order ``fivelink.blocks`` imports them:
#: the tendon files' alphabet, as every choice list shows it).
BLOCK_KINDS: dict[str, BlockKind] = {}


def register(kind: BlockKind) -> BlockKind:
    """Add a block kind under its letter."""
    BLOCK_KINDS[kind.kind] = kind
    return kind
