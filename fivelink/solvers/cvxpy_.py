"""cvxpy backends: OSQP and Clarabel.

The problem is built once per shape with cvxpy Parameters (disciplined parametrized
programming), so later solves skip cvxpy's canonicalization.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..exceptions import SolverFailed
from ..problem import ScaledQP
from .registry import other_solvers_hint


@lru_cache(maxsize=32)
def _parametrized(n: int, m: int, bounded: tuple[bool, ...]):
    import cvxpy as cp

    x = cp.Variable(m)
    R = cp.Parameter((n, m))  # noqa: N806 (maths name)
    d = cp.Parameter(n)
    sqrt_h = cp.Parameter(m, nonneg=True)
    constraints = [R @ x == d, x >= 0]
    idx = [i for i, b in enumerate(bounded) if b]
    ub = cp.Parameter(len(idx)) if idx else None
    if idx:
        constraints.append(x[idx] <= ub)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(sqrt_h, x))), constraints)
    return prob, x, R, d, sqrt_h, ub


def _solve(qp: ScaledQP, solver: str, options: dict) -> tuple[np.ndarray, str]:
    import cvxpy as cp

    bounded = tuple(bool(b) for b in np.isfinite(qp.ub))
    prob, x, R, d, sqrt_h, ub = _parametrized(qp.R.shape[0], qp.R.shape[1], bounded)  # noqa: N806
    R.value, d.value, sqrt_h.value = qp.R, qp.d, np.sqrt(qp.h)
    if ub is not None:
        ub.value = qp.ub[np.isfinite(qp.ub)]
    try:
        prob.solve(solver=solver, **options)
    except cp.error.SolverError as exc:
        raise SolverFailed(solver.lower(), f"{exc}") from None
    if prob.status != cp.OPTIMAL or x.value is None:
        raise SolverFailed(
            solver.lower(), f"status '{prob.status}'", hint=other_solvers_hint(solver.lower())
        )
    return np.asarray(x.value, dtype=float), str(prob.status)


def solve_osqp(qp: ScaledQP) -> tuple[np.ndarray, str]:
    """OSQP through cvxpy, tight tolerances and polishing."""
    return _solve(
        qp, "OSQP", {"eps_abs": 1e-10, "eps_rel": 1e-10, "polishing": True, "max_iter": 200000}
    )


def solve_clarabel(qp: ScaledQP) -> tuple[np.ndarray, str]:
    """Clarabel (interior point) through cvxpy."""
    return _solve(qp, "CLARABEL", {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10})
