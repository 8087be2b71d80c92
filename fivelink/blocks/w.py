"""Block W: a tendon held on one side of a wrapping cylinder fixed in a bone.

Exports: the cylinder (:func:`reference_cylinder`) is OpenSim's WrapCylinder (quadrant toward
the wrapped side) on the block's segment of a GeometryPath and MuJoCo's cylinder geom with a
side site, both exact; a FunctionBasedPath writes the cylinder's closed form in Lepton
(exact when the block's points sit on at most two bodies one hinge apart, else fitted)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm, _np_unit, _unit
from .registry import BlockKind, Cylinder, register

#: Block W: a tendon turned this far or further around its cylinder has no valid geometry [rad]
#: (no thumb pulley turns a tendon by this much; it also keeps the wrap clear of the
#: half-turn where the tangent construction changes branch).
W_MAX_WRAP = math.radians(150.0)


def _cylinder_coordinates(p0, p1, c0, c1):
    """Unit axis, the two points' components normal to it (from ``c0``) and along it."""
    u = _unit(c1 - c0)
    a, b = p0 - c0, p1 - c0
    za, zb = ca.dot(a, u), ca.dot(b, u)
    return u, a - za * u, b - zb * u, za, zb


def length_w(
    p0: ca.SX, p1: ca.SX, c0: ca.SX, c1: ca.SX, radius: ca.SX | float
) -> tuple[ca.SX, ca.SX]:
    r"""Block W: a tendon from ``p0`` to ``p1`` held on one side of a cylinder of radius
    :math:`r` whose axis runs through ``c0`` and ``c1`` (both fixed in one body): a bony
    prominence or pulley under a retinaculum (Lister's tubercle for EPL, the volar plate and
    sheath for FPL), as AnyBody RUHM's wrapping surfaces and OpenSim's WrapCylinder with a
    quadrant. The tendon turns about the axis in the right-hand sense of
    :math:`u = (c_1 - c_0)/|c_1 - c_0|`; swap ``c0`` and ``c1`` to wrap the other side.

    In the plane normal to :math:`u` let :math:`a, b` be the two points' offsets from the
    axis, :math:`d_a = |a|, d_b = |b|`, :math:`arphi \in [0, 2\pi)` the right-handed angle
    from :math:`a` to :math:`b` and :math:`lpha_k = rccos(r/d_k)` the angle between a
    point's offset and its tangent point. The tendon leaves ``p0`` along the tangent line,
    follows the circle through the wrap angle :math:`	heta = arphi - lpha_a - lpha_b`,
    and leaves along the tangent line to ``p1``: planar length
    :math:`L_p = \sqrt{d_a^2 - r^2} + \sqrt{d_b^2 - r^2} + r	heta`. Unrolled onto a plane,
    the geodesic over the cylinder with the axial rise :math:`h = (b - a)\cdot u` is a straight
    line: :math:`L = \sqrt{L_p^2 + h^2}` (the cylinder is infinite; its ends are not modelled).
    When :math:`	heta \le 0` the straight line ``p0`` -> ``p1`` does not touch the cylinder on
    that side and the tendon runs straight, :math:`L = |p_1 - p_0|`. At :math:`	heta = 0`
    (the line tangent to the cylinder) the two agree in value and slope, so lengths and moment
    arms are continuous. A tendon wrapped over a cylinder coaxial with a hinge has that hinge's
    moment arm :math:`r` exactly (the tests use this closed form).

    Margin: :math:`\min(d_a - r,\ d_b - r)` (a point inside the cylinder has no tangent), and
    while wrapped :math:`150^\circ - 	heta` (:data:`W_MAX_WRAP`), otherwise the straight
    length (as block A).
    """
    u, a, b, za, zb = _cylinder_coordinates(p0, p1, c0, c1)
    da, db = _norm(a), _norm(b)
    phi = ca.atan2(ca.dot(ca.cross(a, b), u), ca.dot(a, b))
    phi = ca.if_else(phi < 0, phi + 2 * math.pi, phi)
    ta = ca.sqrt(ca.fmax(da**2 - radius**2, 0.0))
    tb = ca.sqrt(ca.fmax(db**2 - radius**2, 0.0))
    theta = phi - ca.atan2(ta, radius) - ca.atan2(tb, radius)
    planar = ta + tb + radius * theta
    wrapped = ca.sqrt(planar**2 + (zb - za) ** 2)
    straight = _norm(p1 - p0)
    on = theta > 0
    length = ca.if_else(on, wrapped, straight)
    margin = ca.fmin(ca.fmin(da, db) - radius, ca.if_else(on, W_MAX_WRAP - theta, straight))
    return length, margin


def wrap_angle(p0, p1, c0, c1, radius: float) -> float:
    """The wrap angle theta of block W [rad] (negative: the tendon runs straight); NumPy."""
    p0, p1, c0, c1 = (np.asarray(v, dtype=float) for v in (p0, p1, c0, c1))
    u = _np_unit(c1 - c0)
    a, b = p0 - c0, p1 - c0
    a, b = a - a.dot(u) * u, b - b.dot(u) * u
    phi = math.atan2(np.cross(a, b).dot(u), a.dot(b)) % (2 * math.pi)
    da, db = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    return phi - math.acos(min(radius / da, 1.0)) - math.acos(min(radius / db, 1.0))


def sample_w(p0, p1, c0, c1, radius: float, n: int = 24) -> np.ndarray:
    """Points on the W path from ``p0`` to ``p1``: tangent line, helical arc over the
    cylinder, tangent line (or the straight segment when the tendon does not wrap)."""
    p0, p1, c0, c1 = (np.asarray(v, dtype=float) for v in (p0, p1, c0, c1))
    theta = wrap_angle(p0, p1, c0, c1, radius)
    if theta <= 0:
        return np.array([p0, p1])
    u = _np_unit(c1 - c0)
    a, b = p0 - c0, p1 - c0
    za, zb = a.dot(u), b.dot(u)
    a, b = a - za * u, b - zb * u
    ta = math.sqrt(max(a.dot(a) - radius**2, 0.0))
    tb = math.sqrt(max(b.dot(b) - radius**2, 0.0))
    e1 = _np_unit(a)
    e2 = np.cross(u, e1)
    start = math.atan2(ta, radius)  # tangent point of p0, measured from a
    phis = start + np.linspace(0.0, theta, n)
    total = ta + tb + radius * theta
    s = (ta + radius * (phis - start)) / total  # share of the planar length: axial rise
    arc = [
        c0 + radius * (math.cos(f) * e1 + math.sin(f) * e2) + (za + k * (zb - za)) * u
        for f, k in zip(phis, s, strict=True)
    ]
    return np.vstack([p0, np.array(arc), p1])


def _length(b, pos, radius):
    assert b.axis is not None and b.radius is not None  # spec.check_tendon
    r = radius if radius is not None else b.radius
    return length_w(pos[b.points[0]], pos[b.points[1]], pos[b.axis[0]], pos[b.axis[1]], r)


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    assert b.axis is not None and b.radius is not None
    return sample_w(at(b.points[0]), at(b.points[1]), at(b.axis[0]), at(b.axis[1]), b.radius)


def _read(table, defined: set[str]) -> dict:
    """``axis``: two control points on the cylinder's axis."""
    names = table.str_list("axis")
    for a in names:
        if a not in defined:
            raise table.fail(
                "axis", f"unknown control point '{a}'; defined: {', '.join(sorted(defined))}"
            )
    if len(names) != 2:
        raise table.fail("axis", "block W: two control points on the cylinder's axis")
    return {"axis": (names[0], names[1])}


def _check(b, bodies, fail) -> None:
    """The cylinder's axis: two distinct control points on one body."""
    if b.axis is None or len(b.axis) != 2 or b.axis[0] == b.axis[1]:
        raise fail("block W needs 'axis': two different control points on the cylinder's axis")
    if bodies[b.axis[0]] != bodies[b.axis[1]]:
        raise fail(
            f"block W: axis points '{b.axis[0]}' ({bodies[b.axis[0]]}) and '{b.axis[1]}' "
            f"({bodies[b.axis[1]]}) must be on one body"
        )


def reference_cylinder(t, b) -> Cylinder:
    """Block ``b``'s cylinder at the reference posture: on its axis points' body, the axis
    from the first to the second axis point, the wrapped side half way along the right-handed
    turn about the axis from the block's first point to its second."""
    assert b.axis is not None and b.radius is not None  # spec.check_tendon
    c0, c1 = (t.point(n) for n in b.axis)
    u = c1.position - c0.position
    half = 0.5 * float(np.linalg.norm(u))
    u = u / (2 * half)
    mid = 0.5 * (c0.position + c1.position)

    def normal(p):
        v = t.point(p).position - mid
        return v - v.dot(u) * u

    a, e = normal(b.points[0]), normal(b.points[1])
    phi = math.atan2(float(np.cross(a, e).dot(u)), float(a.dot(e))) % (2 * math.pi)
    x = a / np.linalg.norm(a)
    side = math.cos(phi / 2) * x + math.sin(phi / 2) * np.cross(u, x)
    reach = max(abs(float((t.point(n).position - mid) @ u)) for n in b.points)
    return Cylinder(c0.body, mid, u, half, side, b.radius, reach)


def _wrap(t, b, out):
    return out.cylinder(reference_cylinder(t, b))


def _lepton(t, k, forms, prefix):
    b = t.blocks[k]
    assert b.axis is not None and b.radius is not None
    return forms.cylinder(t, (b.points[0], b.points[1], b.axis[0], b.axis[1]), b.radius, prefix)


def _mujoco(t, b, out) -> None:
    out.branch([out.site(b.points[0]), _wrap(t, b, out), out.site(b.points[-1])])


register(
    BlockKind(
        "W",
        "over a wrapping cylinder, held on one side",
        _length,
        _sample,
        has_radius=True,
        read_fields=_read,
        check_fields=_check,
        invalid="a point inside the cylinder or a wrap of 150 deg or more",
        wrap=_wrap,
        geometry_path=True,
        lepton=_lepton,
        mujoco=_mujoco,
    )
)
