"""The OpenSim export's muscle paths: how each block is held (:data:`PATH_MODES`; each kind's
``geometry_path``: :func:`geometry_path`), the wrap objects of the blocks that wrap over a
surface (their kind's ``wrap``: ``WrapCylinder``, ``WrapSphere``) and the two path elements
a muscle gets: a ``GeometryPath`` through its control points with its wraps, or a
``FunctionBasedPath`` whose length is an expression of the coordinates it crosses
(:mod:`.lepton`, with the fits of :mod:`.osim_fits` for the blocks without a closed form).
Lengths [m], angles [rad]."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..blocks import BLOCK_KINDS, Cylinder, Sphere
from ..paths import PathModel
from ..spec import JOINT_NAMES, Tendon
from .xml import body_path, sub, vec

#: How muscles a GeometryPath does not hold exactly are written: ``function`` (FunctionBasedPath of a
#: closed-form expression, :mod:`.lepton`: fivelink's moment arms, exact or to the B/F fits'
#: error, but OpenSim applies the tension as generalized forces, so its JointReaction omits
#: their joint compression) or ``points`` (GeometryPath through the control points:
#: compression included, moment arms those of straight segments).
PATH_MODES = ("function", "points")


def _path_points(t: Tendon) -> list[str]:
    order: list[str] = []
    for b in t.blocks:
        order += [p for p in b.points if not order or p != order[-1]]
    return order


def geometry_path(t: Tendon) -> bool:
    """An OpenSim GeometryPath holds every block of ``t`` exactly (each kind's
    ``geometry_path``): it needs no function-based path and no fit."""
    return all(BLOCK_KINDS[b.kind].geometry_path for b in t.blocks)


#: A WrapCylinder's length, in radii beyond the axial extent of its tendon's two points.
CYLINDER_MARGIN_RADII = 4.0


@dataclass(frozen=True)
class Wrap:
    """A wrap object for block ``block`` of ``muscle``: its OpenSim ``element``
    (WrapCylinder, WrapSphere) on ``body``, its frame (origin [m], body-fixed X-Y-Z angles
    [rad]: z the cylinder axis, x the wrapped side), quadrant, radius [m] and the element's
    further properties ([m])."""

    muscle: str
    block: int
    name: str
    element: str
    body: str
    origin: np.ndarray
    euler: tuple[float, float, float]
    quadrant: str
    radius: float
    extra: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class _WrapObjects:
    """The OpenSim wrap objects of block ``block`` of ``muscle`` (named ``name``), from its
    kind's wrapping surface (:class:`fivelink.blocks.WrapOut`)."""

    muscle: str
    block: int
    name: str

    def cylinder(self, c: Cylinder) -> Wrap:
        """A WrapCylinder: quadrant +x toward the wrapped side, :data:`CYLINDER_MARGIN_RADII`
        radii longer at each end than the tendon's points reach along the axis."""
        frame = np.column_stack([c.side, np.cross(c.axis, c.side), c.axis])
        length = 2 * (c.reach + CYLINDER_MARGIN_RADII * c.radius)
        return Wrap(self.muscle, self.block, self.name, "WrapCylinder", c.body, c.centre,
                    euler_of(frame), "+x", c.radius, (("length", length),))  # fmt: skip

    def sphere(self, s: Sphere) -> Wrap:
        """A WrapSphere (all quadrants: a free obstacle)."""
        return Wrap(self.muscle, self.block, self.name, "WrapSphere", s.body, s.centre,
                    (0.0, 0.0, 0.0), "all", s.radius)  # fmt: skip


def euler_of(r: np.ndarray) -> tuple[float, float, float]:
    """Body-fixed X-Y-Z angles of the rotation matrix ``r`` (columns: the frame's axes)."""
    b = math.asin(max(-1.0, min(1.0, r[0, 2])))
    return math.atan2(-r[1, 2], r[2, 2]), b, math.atan2(-r[0, 1], r[0, 0])


def wrap_objects(pm: PathModel, tendons) -> dict[str, list[Wrap]]:
    """Body -> the wrap objects of the blocks of ``tendons`` (geometry paths) that wrap over a
    surface (their kind's ``wrap``: a W block's cylinder, its axis from the block's first to
    its second axis point, the wrapped side toward the middle of the wrap at the reference
    posture, as the MJCF export's side site; an S block's sphere)."""
    out: dict[str, list[Wrap]] = {}
    for t in tendons:
        for k, b in enumerate(t.blocks):
            wrap = BLOCK_KINDS[b.kind].wrap
            if wrap is None:
                continue
            w = wrap(t, b, _WrapObjects(t.name, k, f"{t.name}_wrap{k + 1}"))
            out.setdefault(w.body, []).append(w)
    return out


def write_wrap(parent: ET.Element, w: Wrap) -> None:
    e = sub(parent, w.element, name=w.name)
    sub(e, "xyz_body_rotation", vec(w.euler))
    sub(e, "translation", vec(w.origin))
    sub(e, "quadrant", w.quadrant)
    sub(e, "radius", repr(float(w.radius)))
    for key, value in w.extra:
        sub(e, key, repr(float(value)))


def _num_text(v: float) -> str:
    return repr(float(v)) if v >= 0 else f"({float(v)!r})"


def write_function_path(
    act: ET.Element,
    expr: tuple[str, tuple[int, ...], dict[int, str]],
    extra: float,
    joint_of: dict[str, str],
) -> None:
    """``act``'s ``FunctionBasedPath``: its length ``extra`` [m] (the constant fivelink's
    path does not model) plus the expression ``expr`` (:func:`.lepton.length_expression`: text,
    the coordinates it uses, how each block is held) of the coordinates it crosses;
    ``joint_of``: coordinate -> the name of its joint in the model."""
    text, used, _how = expr
    path = sub(act, "FunctionBasedPath", name="path")
    sub(
        path,
        "coordinate_paths",
        " ".join(f"/jointset/{joint_of[JOINT_NAMES[c]]}/{JOINT_NAMES[c]}" for c in used),
    )
    lf = sub(path, "length_function")
    fn = sub(lf, "ExpressionBasedFunction")
    head_, _, defs = text.partition("; ")
    sub(fn, "expression", f"{_num_text(extra)}+{head_}" + (f"; {defs}" if defs else ""))
    sub(fn, "variables", " ".join(JOINT_NAMES[c] for c in used))


def write_geometry_path(
    act: ET.Element, t: Tendon, extra: float, wraps: dict[str, list[Wrap]]
) -> None:
    """``act``'s ``GeometryPath`` through ``t``'s control points (when ``extra`` [m] > 0, the
    constant length fivelink's path does not model, a point that far before the first, on the
    first segment's line), each of its wrap objects in ``wraps`` (body -> :class:`Wrap`)
    applied to its own block's segment."""
    path = sub(act, "GeometryPath", name="path")
    pps = sub(path, "PathPointSet")
    pobjs = sub(pps, "objects")
    order = _path_points(t)
    first = 1 if extra > 0.0 else 0  # path point index of order[0]
    if extra > 0.0:
        p0, p1 = t.point(order[0]), t.point(order[1])
        d = p0.position - p1.position
        pp = sub(pobjs, "PathPoint", name=f"{t.name}_unmodelled")
        sub(pp, "socket_parent_frame", body_path(p0.body))
        sub(pp, "location", vec(p0.position + extra * d / np.linalg.norm(d)))
    for k, pname in enumerate(order):
        p = t.point(pname)
        pp = sub(pobjs, "PathPoint", name=f"{t.name}_{k}_{pname}")
        sub(pp, "socket_parent_frame", body_path(p.body))
        sub(pp, "location", vec(p.position))
    sub(pps, "groups")
    mine = [w for ws in wraps.values() for w in ws if w.muscle == t.name]
    if mine:
        pws = sub(path, "PathWrapSet")
        pwobjs = sub(pws, "objects")
        for w in sorted(mine, key=lambda w: w.block):
            i = first + order.index(t.blocks[w.block].points[0]) + 1  # 1-based
            pw = sub(pwobjs, "PathWrap", name=f"{w.name}_pathwrap")
            sub(pw, "wrap_object", w.name)
            sub(pw, "method", "hybrid")
            sub(pw, "range", f"{i} {i + 1}")
        sub(pws, "groups")
