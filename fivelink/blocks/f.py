"""Block F: a fourth-order polynomial arc, C1 with its neighbours.

Exports: as block B, fitted in both formats (a polynomial for OpenSim's FunctionBasedPath,
weighted straight strands for MuJoCo): its shape changes with the joint angles."""

from __future__ import annotations

import functools
import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm, _np_unit, _unit
from .registry import BlockKind, register

#: Block F: tangents more than this far from the chord make the quartic arc invalid [rad].
F_MAX_TANGENT_ANGLE = math.radians(75.0)


#: Gauss-Legendre points of the F arc's length quadrature.
GL_POINTS = 16


@functools.cache
def _gauss_legendre() -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the ``GL_POINTS``-point Gauss-Legendre rule on [-1, 1] (computed
    on first use: ``numpy.polynomial`` is not imported by a solve from the compiled kernel)."""
    return np.polynomial.legendre.leggauss(GL_POINTS)


def _f_coefficients(before, s, e, after):
    """Chord frame and vector coefficients of the F quartic (see ``length_f``)."""
    chord = e - s
    c = _norm(chord)
    x = chord / c
    t1 = _unit(s - before)
    t2 = _unit(after - e)
    a1 = ca.dot(t1, x)
    a2 = ca.dot(t2, x)
    m1 = (t1 - a1 * x) / a1  # slope vector dY/dX at X = 0
    m2 = (t2 - a2 * x) / a2  # slope vector dY/dX at X = c
    coef_a = (m1 + m2) / (2 * c**3)
    coef_b = -(3 * m1 + m2) / (2 * c)
    return c, x, a1, a2, coef_a, coef_b, m1


def length_f(before: ca.SX, s: ca.SX, e: ca.SX, after: ca.SX) -> tuple[ca.SX, ca.SX]:
    r"""Block F: a fourth-order polynomial arc, continuous in position and slope with the
    neighbouring segments (the paper's EPL/EPB dorsal travel over a joint and the FPL
    insertion into the distal phalanx).

    In the chord frame (X from ``s`` toward ``e``, chord length c) the arc is
    :math:`Y = A X^4 + B X^2 + C X + D`, Y a vector normal to the chord. Position continuity
    (Y(0) = Y(c) = 0) and slope continuity with the incoming segment (``before`` -> ``s``,
    slope :math:`m_1`) and the outgoing one (``e`` -> ``after``, slope :math:`m_2`) give
    :math:`D = 0, C = m_1, A = (m_1 + m_2)/(2c^3), B = -(3m_1 + m_2)/(2c)`. When the two
    tangents and the chord are coplanar this is the paper's planar curve; otherwise each
    normal component follows the same law. The length
    :math:`\int_0^c \sqrt{1 + |Y'(X)|^2}\,dX` is taken by 16-point Gauss-Legendre quadrature.

    Margin: :math:`\min(\cos\alpha_1, \cos\alpha_2) - \cos 75^\circ`, with
    :math:`\alpha_k` the angle between tangent k and the chord: a tangent turned 75 deg or more
    from the chord has no graph over it.
    """
    c, _x, a1, a2, coef_a, coef_b, m1 = _f_coefficients(before, s, e, after)
    total = 0
    for xi, wi in zip(*_gauss_legendre(), strict=True):
        xx = 0.5 * c * (xi + 1.0)
        dy = 4 * coef_a * xx**3 + 2 * coef_b * xx + m1
        total = total + wi * ca.sqrt(1 + ca.dot(dy, dy))
    length = 0.5 * c * total
    margin = ca.fmin(a1, a2) - math.cos(F_MAX_TANGENT_ANGLE)
    return length, margin


def sample_f(before, s, e, after, n: int = 16) -> np.ndarray:
    """Points on the F arc from ``s`` to ``e``."""
    before, s, e, after = (np.asarray(v, dtype=float) for v in (before, s, e, after))
    chord = e - s
    c = np.linalg.norm(chord)
    x = chord / c
    t1, t2 = _np_unit(s - before), _np_unit(after - e)
    a1, a2 = t1 @ x, t2 @ x
    m1, m2 = (t1 - a1 * x) / a1, (t2 - a2 * x) / a2
    ca_, cb_ = (m1 + m2) / (2 * c**3), -(3 * m1 + m2) / (2 * c)
    xs = np.linspace(0.0, c, n)
    return np.array([s + xx * x + ca_ * xx**4 + cb_ * xx**2 + m1 * xx for xx in xs])


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    return sample_f(at(b.before), at(b.points[0]), at(b.points[1]), at(b.after))


register(
    BlockKind(
        "F",
        "quartic arc, continuous in slope with its neighbours",
        lambda b, pos, radius: length_f(
            pos[str(b.before)], pos[b.points[0]], pos[b.points[1]], pos[str(b.after)]
        ),
        _sample,
        needs_tangents=True,
        invalid="a tangent is 75 deg or more from the chord",
    )
)
