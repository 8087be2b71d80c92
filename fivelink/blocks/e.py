"""Block E: an extensor tendon's dorsal travel over a joint on a circular arc.

Exports: a FunctionBasedPath writes its own length function out in Lepton (exact); MuJoCo
holds it exactly as its chord on a branch of its own behind a pulley of divisor
1 / :data:`E_LENGTH_RATIO` (a branch's length counts divided by its divisor)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm, _np_unit
from .registry import BlockKind, register

#: Block E: radius of the dorsal arc as a multiple of its chord (the paper's heuristic 1.3).
E_RADIUS_RATIO = 1.3


#: Block E: arc length / chord for an arc of radius 1.3 x chord, 2 rho asin(1 / (2 rho)).
E_LENGTH_RATIO = 2.0 * E_RADIUS_RATIO * math.asin(1.0 / (2.0 * E_RADIUS_RATIO))


def length_e(p0: ca.SX, p1: ca.SX) -> tuple[ca.SX, ca.SX]:
    r"""Block E: an extensor tendon's dorsal travel over a joint on a circular arc through
    its two points, of radius :math:`\rho c` with :math:`\rho = 1.3` and chord :math:`c`.

    The arc subtends :math:`2\arcsin(1/(2\rho))` = 45.2 deg, so its length is
    :math:`L = 2\rho\arcsin(1/(2\rho))\,c` = 1.0265 c: the block acts like its chord with
    1.0265 times the chord's moment arm. The arc bulges away from the joint (dorsally); its
    plane matters only for display. Margin: the chord length.
    """
    c = _norm(p1 - p0)
    return E_LENGTH_RATIO * c, c


def sample_e(p0: np.ndarray, p1: np.ndarray, away_from: np.ndarray, n: int = 16) -> np.ndarray:
    """Points on the E arc from ``p0`` to ``p1``, bulging away from ``away_from``."""
    chord = p1 - p0
    c = np.linalg.norm(chord)
    x = chord / c
    mid = 0.5 * (p0 + p1)
    out = mid - away_from
    out = out - out.dot(x) * x
    yv = _np_unit(out) if np.linalg.norm(out) > 1e-12 else _np_unit(np.cross(x, [0, 0, 1.0]))
    r = E_RADIUS_RATIO * c
    half = math.asin(c / (2 * r))
    centre = mid - yv * r * math.cos(half)
    phis = np.linspace(-half, half, n)
    return np.array([centre + r * (math.cos(p) * yv - math.sin(p) * x) for p in phis])[::-1] * 1.0


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    # bulge away from the joint it crosses (a spherical CMC: from its centre)
    j = dof_names.index(b.joint) if b.joint in dof_names else 0
    return sample_e(at(b.points[0]), at(b.points[1]), axis_points[j])


def _mujoco(t, b, out) -> None:
    out.branch([out.site(b.points[0]), out.site(b.points[-1])], divisor=1.0 / E_LENGTH_RATIO)


register(
    BlockKind(
        "E",
        "dorsal circular arc, radius 1.3 x chord",
        lambda b, pos, radius: length_e(pos[b.points[0]], pos[b.points[1]]),
        _sample,
        needs_joint=True,
        invalid="a zero-length chord",
        lepton=lambda t, k, forms, prefix: forms.closed_form(t, k, prefix),
        mujoco=_mujoco,
    )
)
