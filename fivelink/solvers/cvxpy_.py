"""cvxpy backends: OSQP and Clarabel."""

from __future__ import annotations

import numpy as np

from ..exceptions import SolverFailed
from ..problem import ScaledQP


def _solve(qp: ScaledQP, solver: str, options: dict) -> tuple[np.ndarray, str]:
    import cvxpy as cp

    x = cp.Variable(len(qp.a))
    constraints = [qp.R @ x == qp.d, x >= 0]
    finite = np.isfinite(qp.ub)
    if finite.any():
        constraints.append(x[np.flatnonzero(finite)] <= qp.ub[finite])
    prob = cp.Problem(cp.Minimize(cp.sum_squares(cp.multiply(1.0 / qp.a, x))), constraints)
    try:
        prob.solve(solver=solver, **options)
    except cp.error.SolverError as exc:
        raise SolverFailed(solver.lower(), f"{exc}") from None
    if prob.status != cp.OPTIMAL or x.value is None:
        raise SolverFailed(
            solver.lower(), f"status '{prob.status}'", hint="try --solver clarabel or ipopt"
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
