"""Block S: a tendon over a wrapping sphere (a free obstacle).

Exports: the sphere is OpenSim's WrapSphere on the block's segment of a GeometryPath and
MuJoCo's sphere geom, both exact; a FunctionBasedPath takes a polynomial fitted to its
lengths and moment arms (no Lepton form)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm, _np_unit
from .registry import BlockKind, Sphere, register


def length_s(p0: ca.SX, p1: ca.SX, c: ca.SX, radius: ca.SX | float) -> tuple[ca.SX, ca.SX]:
    r"""Block S: a tendon from ``p0`` to ``p1`` over a sphere of radius :math:`r` centred at
    ``c`` (fixed in one body), when the straight line would cut it (a free obstacle: the
    tendon takes the short way round, as OpenSim's WrapSphere without a quadrant).

    The shortest path lies in the plane through the centre and both points: with
    :math:`a = p_0 - c`, :math:`b = p_1 - c`, :math:`arphi = ngle(a, b) \in [0, \pi]` and
    :math:`lpha_k = rccos(r / d_k)`, the wrap angle is
    :math:`	heta = arphi - lpha_a - lpha_b` and, when :math:`	heta > 0`,
    :math:`L = \sqrt{d_a^2 - r^2} + \sqrt{d_b^2 - r^2} + r	heta` (a great-circle arc between
    the tangent lines); otherwise the line clears the sphere and :math:`L = |p_1 - p_0|`.
    Continuous in value and slope at lift-off, as block W.

    Margin: :math:`\min(d_a, d_b) - r` and, while wrapped, :math:`\sinarphi` (the plane of
    the wrap is undefined when the centre lies on the line through both points).
    """
    a, b = p0 - c, p1 - c
    da, db = _norm(a), _norm(b)
    sin_phi = _norm(ca.cross(a, b))
    phi = ca.atan2(sin_phi, ca.dot(a, b))
    ta = ca.sqrt(ca.fmax(da**2 - radius**2, 0.0))
    tb = ca.sqrt(ca.fmax(db**2 - radius**2, 0.0))
    theta = phi - ca.atan2(ta, radius) - ca.atan2(tb, radius)
    straight = _norm(p1 - p0)
    on = theta > 0
    length = ca.if_else(on, ta + tb + radius * theta, straight)
    margin = ca.fmin(ca.fmin(da, db) - radius, ca.if_else(on, sin_phi / (da * db), straight))
    return length, margin


def wrap_angle_sphere(p0, p1, c, radius: float) -> float:
    """The wrap angle theta of block S [rad] (negative: the tendon runs straight); NumPy."""
    a, b = (np.asarray(v, dtype=float) - np.asarray(c, dtype=float) for v in (p0, p1))
    da, db = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    phi = math.atan2(float(np.linalg.norm(np.cross(a, b))), float(a @ b))
    return phi - math.acos(min(radius / da, 1.0)) - math.acos(min(radius / db, 1.0))


def sample_s(p0, p1, c, radius: float, n: int = 24) -> np.ndarray:
    """Points on the S path from ``p0`` to ``p1``: tangent line, great-circle arc, tangent
    line (or the straight segment when the tendon clears the sphere)."""
    p0, p1, c = (np.asarray(v, dtype=float) for v in (p0, p1, c))
    theta = wrap_angle_sphere(p0, p1, c, radius)
    if theta <= 0:
        return np.array([p0, p1])
    a, b = p0 - c, p1 - c
    e1 = _np_unit(a)
    e2 = b - (b @ e1) * e1
    e2 = _np_unit(e2)
    start = math.acos(min(radius / float(np.linalg.norm(a)), 1.0))
    phis = start + np.linspace(0.0, theta, n)
    arc = [c + radius * (math.cos(f) * e1 + math.sin(f) * e2) for f in phis]
    return np.vstack([p0, np.array(arc), p1])


def _length(b, pos, radius):
    assert b.centre is not None and b.radius is not None  # spec.check_tendon
    r = radius if radius is not None else b.radius
    return length_s(pos[b.points[0]], pos[b.points[1]], pos[b.centre], r)


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    assert b.centre is not None and b.radius is not None
    return sample_s(at(b.points[0]), at(b.points[1]), at(b.centre), b.radius)


def _read(table, defined: set[str]) -> dict:
    """``centre``: the control point at the sphere's centre."""
    return {"centre": table.str("centre", sorted(defined))}


def _check(b, bodies, fail) -> None:
    if b.centre is None:
        raise fail("block S needs 'centre': the control point at the sphere's centre")


def _wrap(t, b, out):
    assert b.centre is not None and b.radius is not None
    c = t.point(b.centre)
    return out.sphere(Sphere(c.body, c.position, b.radius))


def _mujoco(t, b, out) -> None:
    out.branch([out.site(b.points[0]), _wrap(t, b, out), out.site(b.points[-1])])


register(
    BlockKind(
        "S",
        "over a wrapping sphere",
        _length,
        _sample,
        has_radius=True,
        read_fields=_read,
        check_fields=_check,
        invalid="a point inside the sphere or the centre on the tendon's line",
        wrap=_wrap,
        geometry_path=True,
        mujoco=_mujoco,
    )
)
