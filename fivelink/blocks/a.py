"""Block A: a straight polyline through control points carried by their bodies.

Exports: OpenSim holds it exactly as path points of a GeometryPath, and a FunctionBasedPath
as its own length function written out in Lepton; MuJoCo as sites. A tendon transfer may
join the path at any of its points (the rest of the polyline follows), and a transfer's
straight lead merges with a polyline after it."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import casadi as ca
else:
    from .._lazy import casadi as ca

from ._geometry import _norm
from .registry import BlockKind, register

#: The kind of a straight polyline (a tendon transfer's lead through the donor's points).
STRAIGHT = "A"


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


def _mujoco(t, b, out) -> None:
    out.branch([out.site(p) for p in b.points])


def _join(b, following):
    """A polyline followed by another: one polyline (only its kind and points kept)."""
    if following.kind != b.kind:
        return None
    return type(b)(kind=b.kind, points=b.points + following.points[1:])


register(
    BlockKind(
        STRAIGHT,
        "straight polyline",
        lambda b, pos, radius: length_a([pos[p] for p in b.points]),
        _sample,
        polyline=True,
        invalid="a zero-length segment",
        geometry_path=True,
        lepton=lambda t, k, forms, prefix: forms.closed_form(t, k, prefix),
        mujoco=_mujoco,
        rest_from=lambda b, k: dataclasses.replace(b, points=b.points[k:]),
        join=_join,
    )
)
