"""The solution of a stress problem, which checks itself before anyone sees it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import SolverFailed
from .problem import StressProblem
from .records import fast_init
from .tolerances import residual_tolerance
from .units import CM2

#: A muscle carrying more than this force [N] is reported active.
ACTIVE_N = 1e-6
#: Relative tolerance of the KKT checks.
KKT_TOL = 1e-8
#: A muscle stress above this [N/cm^2] is physically implausible whatever the capacity set:
#: it exceeds the specific tension AnyBody's AMMR assigns to human muscle (90 N/cm^2,
#: Body/AAUHuman/HumanModel.any). Used where the problem's capacity set is unknown.
PLAUSIBLE_STRESS_N_PER_CM2 = 100.0


def plausible_stress(capacity: str) -> float:
    """The stress [N/cm^2] above which a muscle exceeds its maximal force in ``capacity``: the
    set's own specific tension (force = PCSA x that tension is the muscle's capacity)."""
    from .io.capacity import capacity_sets

    cs = capacity_sets().get(capacity)
    return PLAUSIBLE_STRESS_N_PER_CM2 if cs is None else cs.specific_tension


@fast_init
@dataclass(frozen=True)
class Solution:
    """Muscle forces at the optimum and how they were found.

    Attributes:
        problem: The problem solved.
        forces: Muscle forces [N], problem column order.
        solver: Backend name.
        status: Backend status.
        solve_time: Backend wall time [s] (without refinement).
        backend_forces: The backend's own answer [N], before the active-set refinement.
        lam: Equilibrium multipliers (5,), scaled units.
        mu: Lower-bound multipliers (m,), scaled units.
        nu: Upper-bound multipliers (m,), scaled units.
        refine_iterations: Active-set iterations.
    """

    problem: StressProblem
    forces: np.ndarray
    solver: str
    status: str
    solve_time: float
    backend_forces: np.ndarray
    lam: np.ndarray
    mu: np.ndarray
    nu: np.ndarray
    refine_iterations: int

    @property
    def stress(self) -> np.ndarray:
        """Muscle stress f / PCSA [N/cm^2]."""
        return self.forces / (self.problem.pcsa / CM2)

    @property
    def active(self) -> np.ndarray:
        """Muscles carrying more than ``ACTIVE_N``."""
        return self.forces > ACTIVE_N

    @property
    def objective(self) -> float:
        """The criterion's value [``problem.criterion.unit``]."""
        return self.problem.objective(self.forces)

    def implausible(self) -> list[tuple[str, float]]:
        """(muscle, stress [N/cm^2]) of the muscles asked for more than their maximal force in
        the problem's capacity set (stress above its specific tension)."""
        limit = plausible_stress(self.problem.pcsa_set)
        return [
            (m, float(s))
            for m, s in zip(self.problem.muscles, self.stress, strict=True)
            if s > limit * (1 + 1e-9)
        ]

    def warnings(self) -> list[str]:
        """Plain-language warnings about a physically implausible result."""
        bad = self.implausible()
        if not bad:
            return []
        limit = plausible_stress(self.problem.pcsa_set)
        parts = ", ".join(f"{m} {s / limit:.0%} ({s:.0f} N/cm^2)" for m, s in bad)
        return [
            f"implausible: {parts} of {'its' if len(bad) == 1 else 'their'} maximal force in "
            f"capacity set {self.problem.pcsa_set} ({limit:g} N/cm^2): more than "
            f"{'this muscle' if len(bad) == 1 else 'these muscles'} can develop; the geometry "
            "or data ask too much"
        ]

    def residual(self) -> np.ndarray:
        """R f + tau per hinge [N·mm]."""
        return self.problem.residual(self.forces)

    def kkt_residuals(self) -> dict[str, float]:
        """Stationarity, dual feasibility, complementarity and bound violations (scaled)."""
        sc = self.problem.scaled()
        x = self.forces
        grad = self.problem.criterion.gradient(x, self.problem.pcsa / CM2)
        stationarity = grad - sc.R.T @ self.lam - self.mu + self.nu
        gap = np.where(np.isfinite(sc.ub), sc.ub - x, 0.0)
        scale = max(float(np.abs(grad).max(initial=0.0)), 1e-300)
        return {
            "stationarity": float(np.abs(stationarity).max(initial=0.0)) / scale,
            "dual_feasibility": max(
                0.0, -min(float(self.mu.min(initial=0.0)), float(self.nu.min(initial=0.0)))
            )
            / scale,
            "complementarity": float(
                (np.abs(self.mu * x) + np.abs(self.nu * gap)).max(initial=0.0)
            )
            / (scale * max(1.0, float(x.max(initial=0.0)))),
            "lower_bound": max(0.0, -float(x.min(initial=0.0))),
            "upper_bound": max(0.0, float((x - sc.ub).max(initial=-np.inf))),
        }

    def check(self, kkt_tol: float = KKT_TOL) -> None:
        """Raise :class:`SolverFailed` unless equilibrium, bounds and KKT all hold (relative
        KKT tolerance ``kkt_tol``; looser only for an iterative non-quadratic solve). A
        measure that is not a number fails."""
        sc = self.problem.scaled()
        for what, a in (("forces", self.forces), ("multipliers", (self.lam, self.mu, self.nu))):
            if not np.isfinite(np.concatenate(a) if isinstance(a, tuple) else a).all():
                raise SolverFailed(self.solver, f"non-finite {what}", self.problem)
        worst = float(np.abs(sc.R @ self.forces - sc.d).max(initial=0.0))
        tol = residual_tolerance(sc.R, self.forces, sc.d)
        if not worst <= tol:
            raise SolverFailed(
                self.solver,
                f"equilibrium residual {worst:.3g} N·mm exceeds {tol:.3g} N·mm",
                self.problem,
            )
        for name, value in self.kkt_residuals().items():
            limit = 0.0 if name in ("lower_bound", "upper_bound") else kkt_tol
            if not value <= limit:
                raise SolverFailed(
                    self.solver, f"KKT check '{name}' = {value:.3g} (limit {limit:g})", self.problem
                )
