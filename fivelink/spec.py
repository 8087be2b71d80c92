"""Frozen data objects of the thumb model: skeleton, tendons, postures and loads. Those of the
what-if and reference data (palsies, transfers, the paper's published values) are in
:mod:`fivelink.spec_whatif`.

All quantities are SI (m, rad, m^2); ``io`` converts from the files' mm, deg and cm^2.
Arrays are read-only.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from .blocks import BLOCK_KINDS

#: Hinges in the paper's order, proximal to distal.
JOINT_NAMES: tuple[str, ...] = ("cmc_fe", "cmc_aa", "mp_fe", "mp_aa", "ip_fe")
#: Joint angles of a posture (the length of q), from the joints' names.
N_ANGLES = len(JOINT_NAMES)
#: Bodies in chain order; body k (k >= 1) is moved by joints 0..k-1.
BODY_NAMES: tuple[str, ...] = (
    "trapezium",
    "cmc_link",
    "metacarpal",
    "mp_link",
    "proximal_phalanx",
    "distal_phalanx",
)
#: The bodies a task's load may be on: the kernel applies the load to the distal phalanx (its
#: moments about every hinge proximal of it), as the paper's four tasks all load the pad.
LOAD_BODIES: tuple[str, ...] = ("distal_phalanx",)
#: The nine muscle-tendon units of the paper.
MUSCLE_NAMES: tuple[str, ...] = ("FPL", "FPB", "EPL", "EPB", "OPP", "ADP", "APL", "APB", "FDI")
#: CMC joint types.
CMC_TYPES: tuple[str, ...] = ("hinges", "spherical")
#: Equilibrium DOFs of a spherical CMC: moments about the trapezium-frame axes through its centre.
BALL_DOFS: tuple[str, ...] = ("cmc_x", "cmc_y", "cmc_z")
#: PCSA sets that every tendon file gives (``[pcsa_cm2]``).
TENDON_PCSA_SETS: tuple[str, ...] = ("jacobson-lieber", "ruhm")
#: Selectable muscle capacity sets (``fivelink/data/capacity/<name>.toml``: each muscle's
#: maximal force and the PCSA the stress criterion divides by); the first is the default.
PCSA_SETS: tuple[str, ...] = ("mobl", "jacobson-lieber", "ruhm")
CAPACITY_SETS = PCSA_SETS
MP_AXIS_ORDERS: tuple[str, ...] = ("fe_proximal", "aa_proximal")


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _same(a: Any, b: Any) -> bool:
    """Equal values of a record's field: arrays by shape and value, tuples and mappings item
    by item, anything else (nested records too) by its own ``==``."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.shape == b.shape
            and bool(np.array_equal(a, b))
        )
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def _eq_by_fields(self: Any, other: object) -> bool:
    """``__eq__`` of a frozen record with array fields: the dataclass's compares tuples of
    fields, and an array's ``==`` has no truth value (two loads of one posture raised)."""
    names = [f.name for f in fields(self) if f.compare]
    if other.__class__ is not self.__class__:
        return NotImplemented
    return all(_same(getattr(self, n), getattr(other, n)) for n in names)


def _by_fields(self: Any) -> tuple[Any, tuple[Any, ...]]:
    """``__reduce__`` of a frozen record: pickled (and deep-copied) as its constructor's
    arguments, so that its checks run again and its arrays are read-only again (a mapping
    proxy, which cannot be pickled, goes as a dict)."""
    values = {f.name: getattr(self, f.name) for f in fields(self) if f.init}
    kwargs = {k: dict(v) if isinstance(v, MappingProxyType) else v for k, v in values.items()}
    cls: type = type(self)
    return functools.partial(cls, **kwargs), ()  # by keyword: kw_only subclasses too


@dataclass(frozen=True)
class Joint:
    """A hinge: a line (point, unit direction) fixed in its parent body.

    Attributes:
        name: One of ``JOINT_NAMES``.
        parent: Body that carries the axis.
        child: Body that the hinge moves.
        point: A point on the axis at the reference posture, trapezium frame [m].
        direction: Unit direction of the axis; positive rotation = flexion or abduction.
        range: Range of motion (lo, hi) [rad].
        source: Where the numbers come from.
    """

    name: str
    parent: str
    child: str
    point: np.ndarray
    direction: np.ndarray
    range: tuple[float, float]
    source: str = ""
    range_source: str = ""

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _frozen(self.point))
        object.__setattr__(self, "direction", _frozen(self.direction))


@dataclass(frozen=True)
class Landmark:
    """A named point fixed in a body, given at the reference posture [m]."""

    name: str
    body: str
    position: np.ndarray
    source: str = ""

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(self.position))


#: Physical joints whose reactions are reported, proximal to distal, with their hinges.
SURFACE_NAMES: tuple[str, ...] = ("cmc", "mp", "ip")
SURFACE_HINGES: Mapping[str, tuple[str, ...]] = MappingProxyType(
    {"cmc": ("cmc_fe", "cmc_aa"), "mp": ("mp_fe", "mp_aa"), "ip": ("ip_fe",)}
)


@dataclass(frozen=True)
class Surface:
    """The distal articular surface of a proximal bone: where a joint reaction is reported.

    Attributes:
        name: ``cmc``, ``mp`` or ``ip``.
        proximal: The bone that carries the surface.
        centre: Reference point of the reaction moment, reference posture [m].
        normal: Unit vector along the proximal bone's long axis, pointing distally, in the
            proximal bone frame (= trapezium frame at the reference posture).
        first_distal: The first bone of the distal free body.
    """

    name: str
    proximal: str
    centre: np.ndarray
    normal: np.ndarray
    first_distal: str
    source: str = ""

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _frozen(self.centre))
        object.__setattr__(self, "normal", _frozen(self.normal))


@dataclass(frozen=True)
class Skeleton:
    """The five-hinge thumb: joints in chain order, landmarks, MP axis order."""

    name: str
    joints: tuple[Joint, ...]
    landmarks: Mapping[str, Landmark]
    mp_axis_order: str = "fe_proximal"
    description: str = ""
    path: str = ""
    surfaces: Mapping[str, Surface] = field(default_factory=dict)
    #: "hinges" (the paper's two CMC hinges) or "spherical" (a ball joint at ``cmc_centre``,
    #: for interposition arthroplasty; the two CMC hinge angles then set its orientation).
    cmc_type: str = "hinges"
    cmc_centre: np.ndarray | None = None
    cmc_source: str = ""
    #: Display only: bone -> (proximal, distal) radius [m] of its solid in the 3D view.
    bone_radii: Mapping[str, tuple[float, float]] = field(default_factory=dict)

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "landmarks", MappingProxyType(dict(self.landmarks)))
        object.__setattr__(self, "surfaces", MappingProxyType(dict(self.surfaces)))
        if self.cmc_centre is not None:
            object.__setattr__(self, "cmc_centre", _frozen(self.cmc_centre))

    def joint(self, name: str) -> Joint:
        """The joint called ``name``."""
        for j in self.joints:
            if j.name == name:
                return j
        from .exceptions import UnknownName

        raise UnknownName("joint", name, JOINT_NAMES)

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits [rad], in ``JOINT_NAMES`` order."""
        return np.array([j.range[0] for j in self.joints])

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits [rad], in ``JOINT_NAMES`` order."""
        return np.array([j.range[1] for j in self.joints])

    @cached_property
    def limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(lower, upper) joint limits [rad] as Python floats, in ``JOINT_NAMES`` order."""
        return (
            tuple(float(j.range[0]) for j in self.joints),
            tuple(float(j.range[1]) for j in self.joints),
        )


@dataclass(frozen=True)
class ControlPoint:
    """A tendon control point fixed in a body, given at the reference posture [m]."""

    name: str
    body: str
    position: np.ndarray
    source: str

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _frozen(self.position))


@dataclass(frozen=True)
class Block:
    """One building block of a tendon path.

    Which fields a kind needs, and how many points, its registered
    :class:`~fivelink.blocks.BlockKind` says (:data:`fivelink.blocks.BLOCK_KINDS`).

    Attributes:
        kind: The kind's letter: ``A`` straight polyline, ``B`` Landsmeer III arc, ``E``
            dorsal circular arc (radius 1.3 x chord), ``F`` quartic arc (C1 with its
            neighbours), ``W`` over a wrapping cylinder, ``S`` over a wrapping sphere, ...
        points: Control points the block runs through, in path order (A: two or more;
            the others: exactly two, start and end).
        joint: Hinge the block crosses (B: the arc lies in the plane normal to it; E: the arc
            bulges away from it).
        before: B and F: point before ``points[0]`` that sets the incoming tangent.
        after: B and F: point after ``points[-1]`` that sets the outgoing tangent.
        axis: W: two control points on the cylinder's axis, on one body; the tendon turns
            about the axis from the first to the second in the right-hand sense.
        radius: W, S: the cylinder's or sphere's radius [m].
        centre: S: the control point at the sphere's centre.
    """

    kind: str
    points: tuple[str, ...]
    joint: str | None = None
    before: str | None = None
    after: str | None = None
    axis: tuple[str, str] | None = None
    radius: float | None = None
    centre: str | None = None


@dataclass(frozen=True)
class Tendon:
    """A muscle-tendon unit: its control points, its blocks and its PCSA sets."""

    name: str
    pattern: str
    points: tuple[ControlPoint, ...]
    blocks: tuple[Block, ...]
    pcsa: Mapping[str, float]  # [m^2] per PCSA set
    pcsa_source: Mapping[str, str]
    description: str = ""
    pattern_note: str = ""
    path: str = ""

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "pcsa", MappingProxyType(dict(self.pcsa)))
        object.__setattr__(self, "pcsa_source", MappingProxyType(dict(self.pcsa_source)))
        check_tendon(self)

    def point(self, name: str) -> ControlPoint:
        """The control point called ``name``."""
        for p in self.points:
            if p.name == name:
                return p
        from .exceptions import UnknownName

        raise UnknownName(f"control point of {self.name}", name, [p.name for p in self.points])


def check_tendon(t: Tendon) -> None:
    """Raise :class:`~fivelink.exceptions.InvalidValue` unless a tendon built in Python is as
    consistent as one read from a file: an identifier name, unique point names in known bodies,
    blocks of registered kinds that name defined points, have the points and fields their kind
    asks for (its :class:`~fivelink.blocks.BlockKind`), join end to start and match the
    pattern, and positive PCSAs. (The file reader checks the same with the file and key in its
    errors.)"""
    from .exceptions import InvalidValue

    def fail(msg: str) -> InvalidValue:
        return InvalidValue(f"tendon '{t.name}': {msg}")

    if not t.name.isidentifier() or not t.name.isascii():
        raise fail("the name must be an ASCII identifier (letters, digits, _; e.g. FDS_IV)")
    names = [p.name for p in t.points]
    if len(set(names)) != len(names):
        raise fail(f"duplicate control point names in {names}")
    for p in t.points:
        if p.body not in BODY_NAMES:
            raise fail(f"point '{p.name}' is on unknown body '{p.body}' ({', '.join(BODY_NAMES)})")
    if not t.blocks:
        raise fail("no blocks")
    bodies = {p.name: p.body for p in t.points}
    for b in t.blocks:
        kind = BLOCK_KINDS.get(b.kind)
        if kind is None:
            raise fail(f"unknown block kind '{b.kind}' ({', '.join(BLOCK_KINDS)})")
        used = [
            *b.points,
            *(x for x in (b.before, b.after, b.centre) if x is not None),
            *(b.axis or ()),
        ]
        missing = [x for x in used if x not in names]
        if missing:
            raise fail(f"block {b.kind} names undefined points {missing}")
        if len(b.points) < 2 or (not kind.polyline and len(b.points) != 2):
            raise fail(f"block {b.kind} has {len(b.points)} points")
        if kind.needs_joint and b.joint not in JOINT_NAMES:
            raise fail(f"block {b.kind} needs its hinge, one of {', '.join(JOINT_NAMES)}")
        if kind.needs_tangents and (b.before is None or b.after is None):
            raise fail(f"block {b.kind} needs 'before' and 'after' points")
        kind.check_fields(b, bodies, fail)
        if kind.has_radius and (b.radius is None or not (np.isfinite(b.radius) and b.radius > 0)):
            raise fail(f"block {b.kind} needs a positive finite radius, got {b.radius}")
    for prev, nxt in zip(t.blocks[:-1], t.blocks[1:], strict=True):
        if prev.points[-1] != nxt.points[0]:
            raise fail(f"blocks do not join ('{prev.points[-1]}' then '{nxt.points[0]}')")
    if t.pattern != "".join(b.kind for b in t.blocks):
        raise fail(f"pattern '{t.pattern}' does not match the blocks")
    bad = {k: v for k, v in t.pcsa.items() if not (np.isfinite(v) and v > 0)}
    if bad:
        raise fail(f"PCSA must be positive, got {bad}")


@dataclass(frozen=True)
class Load:
    """External load on the thumb: unit direction and application point on a body.

    The force applied to the thumb is ``magnitude * direction`` with ``direction`` fixed in
    ``body`` (it turns with the distal phalanx).

    A direction given as an angle in a plane (``plane`` = two orthonormal vectors e1, e2;
    direction = cos(angle) e1 + sin(angle) e2) keeps that parametrization, so that
    :meth:`turned` can sweep it.
    """

    body: str
    point: np.ndarray  # [m], reference posture, trapezium frame
    direction: np.ndarray  # unit, in the body frame (= trapezium frame at reference)
    source: str = ""
    plane: tuple[np.ndarray, np.ndarray] | None = None
    angle: float | None = None  # [rad], in ``plane`` from its first vector

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", _frozen(self.point))
        object.__setattr__(self, "direction", _frozen(self.direction))

    def turned(self, angle: float) -> Load:
        """The same load with its direction at ``angle`` [rad] in its plane."""
        from .exceptions import InvalidValue

        if self.plane is None:
            raise InvalidValue(
                "this load's direction is a fixed vector; give it as direction_from, "
                "direction_toward and direction_angle_deg to sweep it"
            )
        e1, e2 = self.plane
        d = math.cos(angle) * e1 + math.sin(angle) * e2
        return Load(self.body, self.point, d, self.source, self.plane, angle)


@dataclass(frozen=True)
class Posture:
    """A task posture: five joint angles and the load."""

    name: str
    angles: Mapping[str, float]  # [rad]
    load: Load | None
    description: str = ""
    angles_source: str = ""
    path: str = ""
    extra: Mapping[str, str] = field(default_factory=dict)

    __reduce__ = _by_fields
    __eq__ = _eq_by_fields

    def __post_init__(self) -> None:
        object.__setattr__(self, "angles", MappingProxyType(dict(self.angles)))

    @property
    def q(self) -> np.ndarray:
        """Angles [rad] in ``JOINT_NAMES`` order (a new array: the caller's to change)."""
        return self.q_readonly.copy()

    @cached_property
    def q_readonly(self) -> np.ndarray:
        """:attr:`q` as one read-only array shared by every caller (made once: a problem at
        the posture's own angles keeps it without a copy)."""
        q = np.array([self.angles[j] for j in JOINT_NAMES])
        q.flags.writeable = False
        return q

    @cached_property
    def q_values(self) -> tuple[float, ...]:
        """:attr:`q` as Python floats (made once), to compare other angles with."""
        return tuple(self.q_readonly.tolist())


#: Names that moved to :mod:`fivelink.spec_whatif` (a plain solve creates none of them), still
#: importable from here.
_MOVED = ("Palsy", "Transfer", "PaperValues")


def __getattr__(name: str):
    if name in _MOVED:
        from . import spec_whatif

        return getattr(spec_whatif, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
