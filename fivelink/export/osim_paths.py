"""The OpenSim export's muscle paths: how each block is held (:data:`PATH_MODES`,
:data:`GEOMETRY_BLOCKS`), the wrap objects of the W and S blocks (``WrapCylinder``,
``WrapSphere``) and the two path elements a muscle gets: a ``GeometryPath`` through its
control points with its wraps, or a ``FunctionBasedPath`` whose length is an expression of the
coordinates it crosses (:mod:`.lepton`, with the B and F blocks' fits of :mod:`.osim_fits`).
Lengths [m], angles [rad]."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ..paths import PathModel
from ..spec import JOINT_NAMES, Tendon
from .xml import body_path, sub, vec

#: How muscles with B, E, F or W blocks are written: ``function`` (FunctionBasedPath of a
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


#: Blocks an OpenSim GeometryPath holds exactly: A (path points), W (WrapCylinder with a
#: quadrant), S (WrapSphere).
GEOMETRY_BLOCKS = ("A", "W", "S")
#: A WrapCylinder's length, in radii beyond the axial extent of its tendon's two points.
CYLINDER_MARGIN_RADII = 4.0


@dataclass(frozen=True)
class Wrap:
    """A wrap object for block ``block`` of ``muscle``: on ``body``, its frame (origin [m],
    body-fixed X-Y-Z angles [rad]: z the cylinder axis, x the wrapped side), radius and
    length [m]."""

    muscle: str
    block: int
    name: str
    kind: str  # WrapCylinder | WrapSphere
    body: str
    origin: np.ndarray
    euler: tuple[float, float, float]
    radius: float
    length: float


def _euler_of(r: np.ndarray) -> tuple[float, float, float]:
    """Body-fixed X-Y-Z angles of the rotation matrix ``r`` (columns: the frame's axes)."""
    b = math.asin(max(-1.0, min(1.0, r[0, 2])))
    return math.atan2(-r[1, 2], r[2, 2]), b, math.atan2(-r[0, 1], r[0, 0])


def wrap_objects(pm: PathModel, tendons) -> dict[str, list[Wrap]]:
    """Body -> the wrap objects of the W and S blocks of ``tendons`` (geometry paths). A W
    block's cylinder: its axis from the block's first to its second axis point (fivelink's
    tendon turns about it in the right-hand sense), the quadrant +x toward the middle of the
    wrap at the reference posture (as the MJCF export's side site)."""
    out: dict[str, list[Wrap]] = {}
    for t in tendons:
        for k, b in enumerate(t.blocks):
            if b.kind not in "WS":
                continue
            assert b.radius is not None
            name = f"{t.name}_wrap{k + 1}"
            if b.kind == "S":
                assert b.centre is not None
                c = t.point(b.centre)
                w = Wrap(t.name, k, name, "WrapSphere", c.body, c.position, (0.0, 0.0, 0.0),
                          b.radius, 0.0)  # fmt: skip
            else:
                assert b.axis is not None
                c0, c1 = (t.point(n) for n in b.axis)
                u = (c1.position - c0.position) / np.linalg.norm(c1.position - c0.position)
                mid = 0.5 * (c0.position + c1.position)

                def normal(name, mid=mid, u=u, t=t):
                    v = t.point(name).position - mid
                    return v - v.dot(u) * u

                a, e = normal(b.points[0]), normal(b.points[1])
                phi = math.atan2(float(np.cross(a, e).dot(u)), float(a.dot(e))) % (2 * math.pi)
                xa = a / np.linalg.norm(a)
                side = math.cos(phi / 2) * xa + math.sin(phi / 2) * np.cross(u, xa)
                frame = np.column_stack([side, np.cross(u, side), u])
                reach = max(abs(float((t.point(n).position - mid) @ u)) for n in b.points)
                length = 2 * (reach + CYLINDER_MARGIN_RADII * b.radius)
                w = Wrap(t.name, k, name, "WrapCylinder", c0.body, mid, _euler_of(frame),
                          b.radius, length)  # fmt: skip
            out.setdefault(w.body, []).append(w)
    return out


def write_wrap(parent: ET.Element, w: Wrap) -> None:
    e = sub(parent, w.kind, name=w.name)
    sub(e, "xyz_body_rotation", vec(w.euler))
    sub(e, "translation", vec(w.origin))
    sub(e, "quadrant", "+x" if w.kind == "WrapCylinder" else "all")
    sub(e, "radius", repr(float(w.radius)))
    if w.kind == "WrapCylinder":
        sub(e, "length", repr(float(w.length)))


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
