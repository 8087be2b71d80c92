"""Block A: a straight polyline through control points carried by their bodies."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm
from .registry import BlockKind, register


def length_a(points: list[ca.SX]) -> tuple[ca.SX, ca.SX]:
    r"""Block A: a straight polyline through control points carried by their bodies.

    :math:`L = \sum_k |p_{k+1} - p_k|`. Each segment pulls the bodies at its ends along
    itself. Margin: the shortest segment length (a zero-length segment has no direction).
    """
    seg = [_norm(b - a) for a, b in zip(points[:-1], points[1:], strict=True)]
    total = seg[0]
    margin = seg[0]
    for s in seg[1:]:
        total = total + s
        margin = ca.fmin(margin, s)
    return total, margin


def _sample(b, at, dof_names, axis_points, axis_directions) -> np.ndarray:
    return np.array([at(n) for n in b.points])


register(
    BlockKind(
        "A",
        "straight polyline",
        lambda b, pos, radius: length_a([pos[p] for p in b.points]),
        _sample,
        polyline=True,
        invalid="a zero-length segment",
    )
)
