"""The dedicated exact backend: semi-smooth Newton on the equilibrium multipliers with an exact
line search (:mod:`fivelink.kernel.qp`; the compiled kernel runs the same method in C). It
needs neither cvxpy nor scipy, so the default solve imports neither."""

from __future__ import annotations

import numpy as np

from ..exceptions import SolverFailed
from ..kernel import qp as kqp
from ..problem import ScaledQP


def solved_status(iterations: int, residual_nmm: float) -> str:
    """The status text of a QP the exact kernel solved."""
    return f"solved ({iterations} Newton iterations, residual {residual_nmm:.1e} N·mm)"


class KernelInfeasible(SolverFailed):
    """The kernel's NNLS test found no admissible forces (the caller gives the diagnosis)."""


def solve_exact(qp: ScaledQP) -> tuple[np.ndarray, str]:
    """(forces [N], status) of the scaled QP, or raise. Runs the compiled ``fl_qp`` when a C
    compiler is available (the QP-only library, cached like the kernel), else NumPy."""
    x, _lam, status = solve_exact_multipliers(qp)
    return x, status


def solve_exact_multipliers(qp: ScaledQP) -> tuple[np.ndarray, np.ndarray, str]:
    """(forces [N], equilibrium multipliers (n_dof,) [scaled units], status): as
    :func:`solve_exact`, with the multipliers the forces are the primal of."""
    from ..kernel.build import qp_library
    from ..kernel.engine import solve_qp_c

    lib = qp_library()
    if lib is not None:
        status, x, lam, iterations, residual = solve_qp_c(lib, qp.R, qp.d, qp.h, qp.ub)
    else:
        status, x, lam, iterations, residual = kqp.solve_qp(qp.R, qp.d, qp.h, qp.ub)
    if status == kqp.SOLVED:
        return x, lam, solved_status(iterations, residual)
    if status == kqp.INFEASIBLE:
        raise KernelInfeasible("exact", kqp.STATUS_REASONS[status])
    raise SolverFailed("exact", kqp.STATUS_REASONS[status])
