"""Multivariate polynomials in OpenSim's ``MultivariatePolynomialFunction`` convention, and
their least-squares fit to tendon lengths and moment arms.

OpenSim orders the coefficients "in ascending powers starting from the last independent
component": for dimension 2 and order 2 the terms are 1, y, y^2, x, xy, x^2 (x the first
coordinate). :func:`exponents` produces that order; the cross-check in ``tests/opensim``
evaluates the exported functions in OpenSim itself.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache

import numpy as np


@cache
def exponents(dim: int, order: int) -> tuple[tuple[int, ...], ...]:
    """The terms' exponents in OpenSim's order (first coordinate outermost)."""
    if dim == 1:
        return tuple((i,) for i in range(order + 1))
    return tuple((i, *rest) for i in range(order + 1) for rest in exponents(dim - 1, order - i))


def basis(x: np.ndarray, order: int, e: np.ndarray | None = None) -> np.ndarray:
    """Monomials (N, n_terms) of the rows of ``x`` (N, dim) (``e``: only these exponents)."""
    e = np.array(exponents(x.shape[1], order)) if e is None else e
    return np.prod(x[:, None, :] ** e[None, :, :], axis=2)


def basis_gradient(x: np.ndarray, order: int, e: np.ndarray | None = None) -> np.ndarray:
    """d monomial / d x_d: (N, dim, n_terms)."""
    e = np.array(exponents(x.shape[1], order)) if e is None else e
    out = np.empty((x.shape[0], x.shape[1], e.shape[0]))
    for d in range(x.shape[1]):
        ed = e.copy()
        coef = ed[:, d].astype(float)
        ed[:, d] = np.maximum(ed[:, d] - 1, 0)
        out[:, d, :] = coef * np.prod(x[:, None, :] ** ed[None, :, :], axis=2)
    return out


@dataclass(frozen=True)
class PolyFit:
    """A fitted length polynomial L(q) [m] of some coordinates [rad] and its errors.

    Attributes:
        coordinates: Indices (into the five hinges) of its arguments, in argument order.
        order: Largest sum of exponents.
        coefficients: In OpenSim's order (:func:`exponents`).
        length_rms_mm: RMS length error over the test samples [mm].
        arm_max_mm: Largest moment-arm error over the test samples and coordinates [mm].
        arm_rms_mm: RMS moment-arm error [mm].
    """

    coordinates: tuple[int, ...]
    order: int
    coefficients: np.ndarray
    length_rms_mm: float
    arm_max_mm: float
    arm_rms_mm: float

    def _terms(self) -> tuple[np.ndarray, np.ndarray]:
        nz = np.flatnonzero(self.coefficients)
        e = np.array(exponents(len(self.coordinates), self.order))[nz]
        return e, self.coefficients[nz]

    def length(self, q: np.ndarray) -> np.ndarray:
        """Length [m] at postures q (N, 5) [rad]."""
        x = np.atleast_2d(q)[:, self.coordinates]
        e, c = self._terms()
        return basis(x, self.order, e) @ c

    def moment_arms(self, q: np.ndarray) -> np.ndarray:
        """-dL/dq (N, len(coordinates)) [m]."""
        x = np.atleast_2d(q)[:, self.coordinates]
        e, c = self._terms()
        return -np.einsum("ndk,k->nd", basis_gradient(x, self.order, e), c)


def fit_length(
    q_fit: np.ndarray,
    lengths: np.ndarray,
    arms: np.ndarray,
    q_test: np.ndarray,
    lengths_test: np.ndarray,
    arms_test: np.ndarray,
    coordinates: tuple[int, ...],
    order: int,
    groups: Sequence[frozenset[int]] | None = None,
) -> PolyFit:
    """Least squares on lengths [m] and moment arms [m] (N, 5) together, columns scaled for
    conditioning; errors measured on the separate test samples.

    ``groups`` (sets of coordinate indices): a path whose length is a sum of parts, each
    depending on one group (a chain of blocks: each block depends only on the hinges it
    crosses), is fitted with the monomials of one group each; the others stay zero. Far fewer
    unknowns for the same order, so higher orders are affordable."""
    x = q_fit[:, coordinates]
    every = np.array(exponents(len(coordinates), order))
    keep = np.ones(len(every), dtype=bool)
    if groups is not None:
        local = [frozenset(coordinates.index(c) for c in g if c in coordinates) for g in groups]
        keep = np.array([any({d for d, k in enumerate(e) if k} <= g for g in local) for e in every])
    v = basis(x, order, every[keep])
    g = basis_gradient(x, order, every[keep])  # (N, d, K)
    a = np.vstack([v, *(-g[:, d, :] for d in range(len(coordinates)))])
    b = np.concatenate([lengths, *(arms[:, c] for c in coordinates)])
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    coef = np.zeros(keep.size)
    coef[keep] = np.linalg.lstsq(a / scale, b, rcond=None)[0] / scale
    fit = PolyFit(coordinates, order, coef, 0.0, 0.0, 0.0)
    dl = (fit.length(q_test) - lengths_test) * 1e3
    da = (fit.moment_arms(q_test) - arms_test[:, coordinates]) * 1e3
    return PolyFit(
        coordinates,
        order,
        coef,
        float(np.sqrt(np.mean(dl**2))),
        float(np.abs(da).max()),
        float(np.sqrt(np.mean(da**2))),
    )
