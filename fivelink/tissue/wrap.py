r"""Ligament fibres wrapping over bones: the minimum-length path between two insertions that
does not penetrate any bone (paper 002, after Marai et al. 2004), and the forces it puts on the
bones (paper 002 eq. 5-8).

:func:`shortest_path` relaxes a polyline (a taut string): nodes move toward the straight line
between their neighbours, then out of every bone they entered, along the signed distance's
gradient to a clearance; coarse to fine (3 interior nodes, then the segments halved until
they are shorter than ``max_segment``), each level until no node moves more than ``tol``.
Between the bones the free nodes go straight at once (block coordinate descent, see
:func:`_relax`). A node resting on a bone is a wrap contact.

:func:`fibre_forces`: a fibre of tension T pulls each insertion along its first segment
(eq. 5), and presses each wrap contact along the sum of its two segment directions (eq. 7:
:math:`T (\mathbf e_{i-1} + \mathbf e_{i+1})`, the "directional sum of forces passing on
either side of the point"); the forces on the bones and on the fibre balance exactly.

:class:`ViaPath` is the path as fixed points on bones (insertions and wrap contacts in their
bone's frame): a fibre that slides with its bones between two re-solutions of the shortest
path, the way :mod:`fivelink.carpus` integrates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .sdf import SignedDistance

#: Distance kept between a fibre and a bone surface [m], and the default finest segment [m].
CLEARANCE = 0.2e-3
MAX_SEGMENT = 1.0e-3


@dataclass(frozen=True)
class Placed:
    """A bone's signed distance field placed in the common frame: x = R p + t."""

    sdf: SignedDistance
    rotation: np.ndarray
    translation: np.ndarray

    def at(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        local = (points - self.translation) @ self.rotation
        d, g = self.sdf.at(local)
        return d, g @ self.rotation.T


@dataclass(frozen=True)
class WrapPath:
    """A relaxed path: nodes (n, 3) [m] from insertion a to b, and per node the index of the
    bone it rests on (-1: free; the two insertions carry their own bones)."""

    nodes: np.ndarray
    contact: np.ndarray

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.nodes, axis=0), axis=1).sum())


def _relax(nodes, bones, clearance, tol, max_iter):
    """Block coordinate descent on the sum of squared segments (whose minimum, for a fixed node
    count, is the shortest path with equal segments): the runs of free nodes between anchors
    (insertions and nodes resting on a bone) go straight, each resting node to the midpoint of
    its neighbours; then every node out of the bones it entered (it rests there)."""
    n = len(nodes)
    idx = np.arange(n)
    anchor = np.zeros(n, dtype=bool)
    anchor[[0, -1]] = True
    for _ in range(max_iter):
        old = nodes.copy()
        rest = np.flatnonzero(anchor[1:-1]) + 1
        nodes[rest] = 0.5 * (nodes[rest - 1] + nodes[rest + 1])
        a = np.flatnonzero(anchor)
        left = a[np.searchsorted(a, idx, side="right") - 1]
        right = a[np.minimum(np.searchsorted(a, idx, side="left"), len(a) - 1)]
        free = ~anchor
        w = ((idx - left) / np.maximum(right - left, 1))[free]
        nodes[free] = (1 - w)[:, None] * nodes[left[free]] + w[:, None] * nodes[right[free]]
        inner = nodes[1:-1]
        pushed = np.zeros(n - 2, dtype=bool)
        for b in bones:
            d, g = b.at(inner)
            push = np.maximum(clearance - d, 0.0)
            inner = inner + push[:, None] * g
            pushed |= push > 0
        nodes[1:-1] = inner
        anchor[1:-1] = pushed
        if np.abs(nodes - old).max() < tol:
            break
    return nodes


def shortest_path(
    a: np.ndarray,
    b: np.ndarray,
    bones: Sequence[Placed],
    *,
    clearance: float = CLEARANCE,
    max_segment: float = MAX_SEGMENT,
    tol: float = 1e-7,
    max_iter: int = 300,
    start: np.ndarray | None = None,
) -> WrapPath:
    """The minimum-length path from a to b [m] around ``bones`` (see module docstring).
    ``start``: nodes of an earlier path to continue from (warm start, same node count)."""
    if start is not None:
        nodes = np.array(start, dtype=float)
        nodes[0], nodes[-1] = a, b
        nodes = _relax(nodes, bones, clearance, tol, max_iter)
    else:
        nodes = np.linspace(a, b, 5)
        while True:
            nodes = _relax(nodes, bones, clearance, tol, max_iter)
            seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1).max()
            if seg <= max_segment:
                break
            mids = 0.5 * (nodes[:-1] + nodes[1:])
            fine = np.empty((2 * len(nodes) - 1, 3))
            fine[0::2], fine[1::2] = nodes, mids
            nodes = fine
    contact = -np.ones(len(nodes), dtype=int)
    for k, bone in enumerate(bones):
        d, _ = bone.at(nodes[1:-1])
        on = d < clearance * 1.5
        contact[1:-1][on & (contact[1:-1] < 0)] = k
    return WrapPath(nodes, contact)


def fibre_forces(nodes: np.ndarray, tension: float | np.ndarray) -> np.ndarray:
    """The force [N] the fibre puts on whatever holds each node (n, 3): the insertions pulled
    toward their neighbour, each interior node pressed along the sum of its two segment
    directions (eq. 5 and 7). Free interior nodes of a straight path get ~0."""
    e = np.diff(nodes, axis=0)
    e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
    f = np.zeros_like(nodes)
    f[:-1] += e
    f[1:] -= e
    return np.asarray(tension) * f


@dataclass(frozen=True)
class ViaPath:
    """Fibres as points fixed on bones: ``points`` (n, 3) in their bone's frame, ``bone`` (n,)
    the index of the bone carrying each, ``fibre`` (n,) the fibre of each point; a fibre's
    points are consecutive, from one insertion to the other."""

    points: np.ndarray
    bone: np.ndarray
    fibre: np.ndarray

    def world(self, rotations: np.ndarray, translations: np.ndarray) -> np.ndarray:
        """The points in the common frame, for bone placements (n_bones, 3, 3), (n_bones, 3)."""
        r = rotations[self.bone]
        return np.einsum("nij,nj->ni", r, self.points) + translations[self.bone]

    def lengths(self, world: np.ndarray, n_fibres: int) -> np.ndarray:
        same = self.fibre[1:] == self.fibre[:-1]
        seg = np.linalg.norm(np.diff(world, axis=0), axis=1) * same
        return np.bincount(self.fibre[1:], weights=seg, minlength=n_fibres)

    def forces(self, world: np.ndarray, tension: np.ndarray) -> np.ndarray:
        """Per point the force [N] on its bone (eq. 5 and 7), fibres of ``tension`` (n_fibres,)."""
        e = np.diff(world, axis=0)
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
        same = (self.fibre[1:] == self.fibre[:-1]).astype(float)
        t = tension[self.fibre[1:]] * same
        f = np.zeros_like(world)
        f[:-1] += e * t[:, None]
        f[1:] -= e * t[:, None]
        return f


def via_path(
    paths: Sequence[tuple[WrapPath, int, int]],
    bones_of: Sequence[Sequence[int]],
    rotations: np.ndarray,
    translations: np.ndarray,
) -> ViaPath:
    """Compress relaxed paths into a :class:`ViaPath`: for fibre k, ``paths[k]`` is its path
    with the bone indices of its two insertions, ``bones_of[k]`` the bone index of each of the
    path's obstacles (its ``contact`` values); placements as in :meth:`ViaPath.world`."""
    pts, bone, fib = [], [], []
    for k, ((path, ia, ib), owners) in enumerate(zip(paths, bones_of, strict=True)):
        keep = [0, *np.flatnonzero(path.contact >= 0).tolist(), len(path.nodes) - 1]
        for j in keep:
            if j == 0:
                bj = ia
            elif j == len(path.nodes) - 1:
                bj = ib
            else:
                bj = owners[path.contact[j]]
            r, t = rotations[bj], translations[bj]
            pts.append(r.T @ (path.nodes[j] - t))
            bone.append(bj)
            fib.append(k)
    return ViaPath(np.array(pts), np.array(bone), np.array(fib))
