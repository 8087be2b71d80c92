"""Backends for the stress problem and the one entry point, :func:`solve`.

Every backend's answer is refined on its active set (``activeset.refine``) and checked
(``Solution.check``); a backend that did not converge, or an answer that fails a check, raises
:class:`~fivelink.exceptions.SolverFailed`. Loads that no non-negative forces can balance are
detected first by non-negative least squares and raise
:class:`~fivelink.exceptions.InfeasibleLoad`.
"""

from __future__ import annotations

import time

import numpy as np

from ..exceptions import SolverFailed
from ..problem import ScaledQP, StressProblem
from ..solution import Solution
from ..tolerances import FEASIBILITY_TOL_NMM, residual_tolerance
from .feasibility import check_feasible, closest_balance
from .registry import BACKENDS, available_solvers, get_backend, other_solvers_hint

#: Backends in order of preference; the first is the default.
SOLVERS: tuple[str, ...] = tuple(BACKENDS)


def independent_rows(qp: ScaledQP) -> ScaledQP:
    """The same QP with linearly dependent equilibrium rows dropped (e.g. a hinge that no
    remaining muscle crosses and that the load does not load): backends such as IPOPT
    refuse redundant equality constraints. Feasibility was checked before."""
    from scipy.linalg import qr

    _, r, perm = qr(qp.R.T, pivoting=True, mode="economic")
    diag = np.abs(np.diag(r)) if r.size else np.zeros(0)
    rank = int(np.sum(diag > 1e-10 * max(1.0, diag.max() if diag.size else 1.0)))
    rows = np.sort(perm[:rank])
    return ScaledQP(R=qp.R[rows], d=qp.d[rows], h=qp.h, ub=qp.ub)


def solve(problem: StressProblem, solver: str = SOLVERS[0]) -> Solution:
    """Solve, refine and check.

    Args:
        problem: From :func:`~fivelink.problem.build_problem`.
        solver: One of ``SOLVERS``.

    Raises:
        UnknownName: unknown solver.
        InfeasibleLoad: no admissible forces balance the load.
        SolverFailed: the backend did not converge or its answer fails the checks.
    """
    from ..activeset import refine  # the kernel's solve (kernel_solution) refines nothing

    if not problem.criterion.quadratic:  # a criterion that is no QP solves itself
        return problem.criterion.solve(problem, solve, check_feasible)
    backend = get_backend(solver)
    qp = problem.scaled()
    if solver == "exact":
        x0, status, elapsed = _solve_exact(problem, qp, backend)
    else:
        x0, status, elapsed = _solve_general(problem, qp, solver, backend)
    result = refine(qp.R, qp.d, qp.h, qp.ub, x0)
    if not result.converged:
        raise SolverFailed(
            solver,
            f"active-set refinement did not converge after {result.iterations} iterations (backend status '{status}')",
            problem,
        )
    solution = Solution(
        problem=problem,
        forces=result.x,
        solver=solver,
        status=status,
        solve_time=elapsed,
        backend_forces=np.asarray(x0, dtype=float),
        lam=result.lam,
        mu=result.mu,
        nu=result.nu,
        refine_iterations=result.iterations,
    )
    solution.check()
    return solution


def kernel_solution(
    problem: StressProblem,
    forces: np.ndarray,
    lam: np.ndarray,
    mu: np.ndarray,
    nu: np.ndarray,
    status: str,
    elapsed: float,
) -> Solution:
    """The batch kernel's answer at one posture as a solution, in the problem's columns:
    forces [N], equilibrium multipliers ``lam`` and bound multipliers ``mu``, ``nu`` (scaled
    units), with no active-set refinement. Checked by the kernel: it reports a solution
    only when the equilibrium residual is within
    :func:`~fivelink.tolerances.residual_tolerance` (else ``CHECK_FAILED``), and its forces
    are the primal of its multipliers, x = clip(R^T lam / 2h, 0, ub), so bounds,
    complementarity and the signs of mu = g (where x = 0) and nu = -g (where x = ub),
    g = 2 h x - R^T lam, hold by construction and stationarity to round-off
    (:meth:`~fivelink.solution.Solution.check` passes on it: tested)."""
    return Solution(
        problem=problem,
        forces=forces,
        solver="exact",
        status=status,
        solve_time=elapsed,
        backend_forces=forces,
        lam=lam,
        mu=mu,
        nu=nu,
        refine_iterations=0,
    )


def _solve_exact(problem: StressProblem, qp: ScaledQP, backend):
    """The exact kernel; its infeasibility verdict is diagnosed by NNLS, and a problem it
    does not solve goes to the general backends (say so in the status)."""
    from .exact import KernelInfeasible

    start = time.perf_counter()
    try:
        x0, status = backend(qp)
        return x0, status, time.perf_counter() - start
    except KernelInfeasible:
        reason = "kernel NNLS and scipy disagree on feasibility"
    except SolverFailed as exc:
        reason = exc.status
    check_feasible(problem)  # raises InfeasibleLoad with the unbalanced hinges
    try:
        x0, other, status, elapsed = fallback_solve(qp)
    except SolverFailed:
        raise SolverFailed(
            "exact", reason, problem, hint="the general backends failed too"
        ) from None
    return x0, f"exact kernel: {reason}; solved by {other} ({status})", elapsed


#: The general backends tried, in order, when the exact kernel does not solve a problem.
FALLBACK_BACKENDS = ("osqp", "clarabel")


def fallback_solve(qp: ScaledQP) -> tuple[np.ndarray, str, str, float]:
    """(x [N], backend, status, wall time [s]) from the first installed backend of
    ``FALLBACK_BACKENDS`` whose answer, made exact on its active set, balances a QP known to
    be feasible within ``residual_tolerance``; SolverFailed if none does."""
    from ..activeset import refine

    for name in FALLBACK_BACKENDS:
        if BACKENDS[name].available():
            try:
                x0, status, elapsed = backend_solve(qp, get_backend(name))
            except SolverFailed:
                continue
            result = refine(qp.R, qp.d, qp.h, qp.ub, x0)
            if result.converged and np.max(
                np.abs(qp.R @ result.x - qp.d), initial=0.0
            ) <= residual_tolerance(qp.R, result.x, qp.d):
                return result.x, name, status, elapsed
    raise SolverFailed("+".join(FALLBACK_BACKENDS), "every general backend failed")


def _solve_general(problem: StressProblem, qp: ScaledQP, solver: str, backend):
    """A general backend: NNLS feasibility first, redundant rows dropped; a backend that
    fails on a load NNLS can balance says so and names the other solvers."""
    check_feasible(problem)
    try:
        return backend_solve(qp, backend)
    except SolverFailed as exc:
        raise SolverFailed(
            solver,
            f"{exc.status}; the load can be balanced (non-negative least squares)",
            problem,
            hint=other_solvers_hint(solver),
        ) from None


def backend_solve(qp: ScaledQP, backend) -> tuple[np.ndarray, str, float]:
    """(x0 [N], status, wall time [s]) of a general backend on a feasible QP, redundant rows
    dropped (IPOPT refuses them); the caller refines and checks."""
    reduced = independent_rows(qp)
    if np.max(np.abs(qp.d)) == 0.0:
        x0, status, elapsed = np.zeros(len(qp.h)), "zero load", 0.0
    elif reduced.R.shape[0] >= len(qp.h):
        # as many independent equations as muscles: the forces are determined, nothing to optimize
        x0, status, elapsed = (
            np.linalg.lstsq(reduced.R, reduced.d, rcond=None)[0],
            "determined",
            0.0,
        )
    else:
        # solve for y = x / s with moments of order 100 N·mm whatever the load: the backends'
        # tolerances and interior-point scalings are tuned for numbers of order 1
        s = max(1.0, float(np.max(np.abs(reduced.d))) / 100.0)
        start = time.perf_counter()
        y, status = backend(ScaledQP(R=reduced.R, d=reduced.d / s, h=reduced.h, ub=reduced.ub / s))
        elapsed = time.perf_counter() - start
        x0 = s * np.asarray(y, dtype=float)
    return x0, status, elapsed


__all__ = [
    "BACKENDS",
    "FEASIBILITY_TOL_NMM",
    "SOLVERS",
    "available_solvers",
    "backend_solve",
    "check_feasible",
    "closest_balance",
    "fallback_solve",
    "get_backend",
    "independent_rows",
    "solve",
]
