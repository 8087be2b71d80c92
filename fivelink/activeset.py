r"""Exact solution of the stress QP on an active set, started from a backend's answer.

The QP ``min sum w_i x_i^2  s.t.  R x = d, 0 <= x <= ub`` (w = 1/a^2) is strictly convex, so
its optimum is unique. Backends (OSQP, Clarabel, IPOPT) stop at their tolerances; here the
active set they found is made exact: the equality-constrained QP on the free muscles is solved
from its KKT system, and muscles are moved between the free, lower and upper sets until the
primal and dual conditions hold (a primal-dual active-set iteration). All backends then agree
to round-off.

KKT: :math:`2Wx - R^T\lambda - \mu + \nu = 0`, :math:`\mu, \nu \ge 0`, :math:`\mu_i x_i = 0`,
:math:`\nu_i (ub_i - x_i) = 0`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Relative tolerance of the sign tests (of forces and multipliers).
SIGN_TOL = 1e-10


@dataclass(frozen=True)
class ActiveSetResult:
    """x [N], lambda (5,) [N/mm·(N/cm^2)^2 units], bound multipliers, sets, iterations."""

    x: np.ndarray
    lam: np.ndarray
    mu: np.ndarray  # lower-bound multipliers (>= 0 where x = 0)
    nu: np.ndarray  # upper-bound multipliers (>= 0 where x = ub)
    lower: np.ndarray  # bool
    upper: np.ndarray  # bool
    iterations: int
    converged: bool


def _solve_free(R, d, w, ub, lower, upper):
    free = ~(lower | upper)
    x = np.zeros(len(w))
    x[upper] = ub[upper]
    rhs = d - R[:, upper] @ ub[upper]
    rf = R[:, free]
    nf, nc = int(free.sum()), R.shape[0]
    kkt = np.zeros((nf + nc, nf + nc))
    kkt[:nf, :nf] = np.diag(2.0 * w[free])
    kkt[:nf, nf:] = -rf.T
    kkt[nf:, :nf] = rf
    sol = np.linalg.lstsq(kkt, np.concatenate([np.zeros(nf), rhs]), rcond=None)[0]
    for _ in range(2):  # iterative refinement: the KKT matrix mixes scales
        resid = np.concatenate([np.zeros(nf), rhs]) - kkt @ sol
        sol = sol + np.linalg.lstsq(kkt, resid, rcond=None)[0]
    x[free] = sol[:nf]
    lam = sol[nf:]
    g = 2.0 * w * x - R.T @ lam
    return x, lam, g


def refine(
    R: np.ndarray, d: np.ndarray, w: np.ndarray, ub: np.ndarray, x0: np.ndarray
) -> ActiveSetResult:
    """Make a backend solution ``x0`` exact (see module docstring).

    The active set is read off ``x0`` at a few thresholds (a backend at its tolerance may
    leave an inactive muscle at 1e-7 of the largest force, or an active one below it); the
    first classification from which the iteration reaches the KKT point wins.
    """
    for threshold in (1e-6, 1e-9, 1e-4):
        result = _refine_from(R, d, w, ub, x0, threshold)
        if result.converged:
            return result
    return _refine_from(R, d, w, ub, x0, 1e-3)


def _refine_from(R, d, w, ub, x0, threshold) -> ActiveSetResult:  # noqa: N803 (maths names)
    m = len(w)
    scale = max(float(np.max(np.abs(x0))), 1.0)
    finite_ub = np.isfinite(ub)
    lower = x0 <= threshold * scale
    upper = finite_ub & (x0 >= ub - threshold * scale) & ~lower
    gscale = max(float(np.max(2.0 * w * np.abs(x0))), 1e-300)
    seen = set()
    for it in range(1, 4 * m + 10):
        x, lam, g = _solve_free(R, d, w, ub, lower, upper)
        free = ~(lower | upper)
        # primal: free forces must lie within their bounds
        neg = free & (x < -SIGN_TOL * scale)
        over = free & finite_ub & (x > ub + SIGN_TOL * scale)
        # dual: bound multipliers must be non-negative
        mu = np.where(lower, g, 0.0)
        nu = np.where(upper, -g, 0.0)
        bad_mu = lower & (mu < -SIGN_TOL * gscale)
        bad_nu = upper & (nu < -SIGN_TOL * gscale)
        if not (neg.any() or over.any() or bad_mu.any() or bad_nu.any()):
            x = np.where(lower, 0.0, x)
            return ActiveSetResult(x, lam, mu, nu, lower, upper, it, True)
        key = (lower.tobytes(), upper.tobytes())
        if key in seen:
            break
        seen.add(key)
        lower, upper = lower.copy(), upper.copy()
        if neg.any() or over.any():
            # fix the worst primal violation at its bound
            viol = np.where(neg, -x, 0.0) + np.where(over, x - np.where(finite_ub, ub, 0.0), 0.0)
            i = int(np.argmax(viol))
            if neg[i]:
                lower[i] = True
            else:
                upper[i] = True
        else:
            # release the worst dual violation
            viol = np.where(bad_mu, -mu, 0.0) + np.where(bad_nu, -nu, 0.0)
            i = int(np.argmax(viol))
            lower[i] = upper[i] = False
    return ActiveSetResult(x, lam, mu, nu, lower, upper, it, False)
