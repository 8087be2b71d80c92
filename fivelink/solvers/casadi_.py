"""CasADi backend: IPOPT on the stress problem."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..exceptions import SolverFailed
from ..problem import ScaledQP
from .registry import other_solvers_hint


@lru_cache(maxsize=16)
def _ipopt(m: int, n: int):
    """IPOPT for m muscles and n equilibrium rows; data enter as parameters, so one
    compiled solver serves every posture of that size."""
    import casadi as ca

    x = ca.SX.sym("x", m)
    p = ca.SX.sym("p", n * m + n + m)
    R = ca.reshape(p[: n * m], n, m)  # noqa: N806 (maths name)
    d = p[n * m : n * m + n]
    h = p[n * m + n :]
    nlp = {"x": x, "p": p, "f": ca.dot(h, x * x), "g": R @ x - d}
    opts: dict = {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-10,
        "ipopt.max_iter": 3000,
        "ipopt.hessian_constant": "yes",
        "ipopt.jac_c_constant": "yes",
    }
    return ca.nlpsol(f"stress_qp_{m}x{n}", "ipopt", nlp, opts)


def solve_ipopt(qp: ScaledQP) -> tuple[np.ndarray, str]:
    """IPOPT through CasADi's ``nlpsol``."""
    m = len(qp.h)
    solver = _ipopt(m, qp.R.shape[0])
    params = np.concatenate([qp.R.ravel(order="F"), qp.d, qp.h])
    ub = np.where(np.isfinite(qp.ub), qp.ub, np.inf)
    out = solver(x0=np.ones(m), p=params, lbx=0.0, ubx=ub, lbg=0.0, ubg=0.0)
    status = solver.stats()["return_status"]
    if status != "Solve_Succeeded":
        raise SolverFailed("ipopt", f"status '{status}'", hint=other_solvers_hint("ipopt"))
    return np.asarray(out["x"]).ravel(), status
