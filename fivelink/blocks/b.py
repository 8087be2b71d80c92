"""Block B: Landsmeer's third model over a hinge.

Exports: its arc changes shape with the joint angle, so neither format holds it exactly (no
``geometry_path``, ``lepton`` or ``mujoco`` form): OpenSim's FunctionBasedPath takes a
polynomial fitted to its lengths and moment arms, MuJoCo weighted straight strands."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _np_unit, _unit
from .registry import BlockKind, register


def _theta_over_tan_half(theta: ca.SX) -> ca.SX:
    """theta / tan(theta / 2), smooth through theta = 0 (where it is 2)."""
    small = ca.fabs(theta) < 1e-4
    safe = ca.if_else(small, 1.0, theta)
    exact = safe * ca.cos(safe / 2) / ca.sin(safe / 2)
    series = 2.0 - theta**2 / 6.0 - theta**4 / 360.0
    return ca.if_else(small, series, exact)


def length_b(
    before: ca.SX, s1: ca.SX, s2: ca.SX, after: ca.SX, a: ca.SX, a_plus_u: ca.SX
) -> tuple[ca.SX, ca.SX]:
    r"""Block B: Landsmeer's third model over a hinge.

    The tendon leaves a sheath fixed to the proximal bone at ``s1`` (sheath line from
    ``before`` through ``s1``) and enters one fixed to the distal bone at ``s2`` (sheath line
    from ``s2`` toward ``after``). Between them it follows the circular arc tangent to both
    sheath lines, in the plane normal to the hinge axis (through ``a``, direction toward
    ``a_plus_u``).

    In that plane let :math:`\theta` be the angle the sheath lines turn through (signed about
    the axis), :math:`d_k` the distance along sheath line k from the foot of the axis to the
    sheath end, and :math:`y_k` the line's offset from the axis, positive on the inside of the
    turn. With :math:`d = (d_1 + d_2)/2` and :math:`y = (y_1 + y_2)/2` the planar arc is

    .. math:: L_p = d\,\theta / \tan(\theta/2) - y\,\theta,

    exact for Landsmeer's symmetric case (sheath ends at distance d from the joint along each
    bone, offset y): the tendon shortens by :math:`y\theta + 2d - d\theta/\tan(\theta/2)`
    against the straight :math:`2d`, and its moment arm
    :math:`y - d/\tan(\theta/2) + d\theta/(2\sin^2(\theta/2))` = :math:`y + d\theta/3 + ...`
    grows with flexion. For unequal d_k or y_k the means make the arc of the symmetric joint
    that has the same mean sheath geometry. The axial offset :math:`h` of the sheath ends
    along the hinge axis adds a helical rise: :math:`L = \sqrt{L_p^2 + h^2}`.

    When the arc no longer fits: the arc's tangent length is
    :math:`e = d - y\tan(\theta/2)`; once :math:`e \le 0` (flexion beyond
    :math:`2\arctan(d/y)`) the arc would have to pass through the joint and the model has no
    geometry. The margin returned is :math:`e / d` (and :math:`d` must be positive);
    ``paths`` raises :class:`~fivelink.exceptions.PathGeometryError` when it is not positive.
    """
    n = _unit(a_plus_u - a)

    def proj(v: ca.SX) -> ca.SX:
        return v - ca.dot(v, n) * n

    t1 = _unit(proj(s1 - before))
    t2 = _unit(proj(after - s2))
    theta = ca.atan2(ca.dot(ca.cross(t1, t2), n), ca.dot(t1, t2))
    d1 = ca.dot(proj(a - s1), t1)
    d2 = ca.dot(proj(s2 - a), t2)
    y1 = ca.dot(proj(s1 - a), ca.cross(n, t1))
    y2 = ca.dot(proj(s2 - a), ca.cross(n, t2))
    d = 0.5 * (d1 + d2)
    y = 0.5 * (y1 + y2)
    planar = d * _theta_over_tan_half(theta) - y * theta
    h = ca.dot(s2 - s1, n)
    length = ca.sqrt(planar**2 + h**2)
    e = d - y * ca.tan(theta / 2)
    margin = ca.fmin(e / d, d)
    return length, margin


def sample_b(before, s1, s2, after, a, u, n: int = 24) -> np.ndarray:
    """Points on the B path from ``s1`` to ``s2``: in the plane normal to the axis, the
    circular arc tangent to both sheath lines with the model's tangent length
    e = d - y tan(theta/2) measured from the lines' intersection (in the symmetric case the
    arc starts and ends at the sheath ends), joined to the sheath ends along the sheath lines,
    and lifted linearly along the axis by the sheath ends' axial offset."""
    before, s1, s2, after, a = (np.asarray(v, dtype=float) for v in (before, s1, s2, after, a))
    nrm = _np_unit(np.asarray(u, dtype=float))

    def proj(v):
        return v - v.dot(nrm) * nrm

    p1, p2 = a + proj(s1 - a), a + proj(s2 - a)
    t1, t2 = _np_unit(proj(s1 - before)), _np_unit(proj(after - s2))
    theta = math.atan2(np.cross(t1, t2).dot(nrm), t1.dot(t2))
    lift = (s2 - s1).dot(nrm)
    if abs(theta) < 1e-6:
        planar = np.linspace(p1, p2, n)
    else:
        d = 0.5 * ((a - p1).dot(t1) + (p2 - a).dot(t2))
        y = 0.5 * ((p1 - a).dot(np.cross(nrm, t1)) + (p2 - a).dot(np.cross(nrm, t2)))
        e = d - y * math.tan(theta / 2)
        w = p2 - p1  # intersection I = p1 + lam t1 of the two sheath lines
        lam = np.cross(w, t2).dot(nrm) / np.cross(t1, t2).dot(nrm)
        corner = p1 + lam * t1
        q1 = corner - e * t1  # where the arc leaves the proximal sheath line
        radius = e / math.tan(theta / 2)
        centre = q1 + radius * np.cross(nrm, t1)
        r0 = q1 - centre
        phis = np.linspace(0.0, theta, n)
        arc = np.array([centre + math.cos(f) * r0 + math.sin(f) * np.cross(nrm, r0) for f in phis])
        planar = np.vstack([p1, arc, p2])
    # lift in proportion to the planar arc length: a helix over the arc, as in the model
    steps = np.linalg.norm(np.diff(planar, axis=0), axis=1)
    k = np.concatenate([[0.0], np.cumsum(steps)]) / max(steps.sum(), 1e-300)
    return planar + (s1 - p1) + k[:, None] * lift * nrm


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    j = dof_names.index(b.joint)
    return sample_b(
        at(b.before),
        at(b.points[0]),
        at(b.points[1]),
        at(b.after),
        axis_points[j],
        axis_directions[j],
    )


register(
    BlockKind(
        "B",
        "Landsmeer model III arc over a hinge",
        lambda b, pos, radius: length_b(
            pos[str(b.before)],
            pos[b.points[0]],
            pos[b.points[1]],
            pos[str(b.after)],
            pos[f"axis:{b.joint}"],
            pos[f"axis:{b.joint}+u"],
        ),
        _sample,
        needs_joint=True,
        needs_tangents=True,
        hinge_nodes=True,
        invalid="the Landsmeer arc no longer fits",
    )
)
