"""Criteria side by side, each optimum verified independently: cubed stress by SciPy SLSQP,
min-max stress by bisection on the stress cap with a non-negative least-squares feasibility
test, and min-max's largest stress no larger than any other criterion's."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

import fivelink as fl
from fivelink.criteria import get_criterion
from fivelink.exceptions import InvalidValue, UnknownName
from fivelink.problem import build_problem
from fivelink.solvers import solve
from fivelink.units import CM2


@pytest.mark.parametrize("name", fl.available("postures"))
def test_cubed_stress_equals_slsqp(paths, task_postures, name):
    problem = build_problem(paths, task_postures[name], criterion="cubed-stress")
    sol = solve(problem)
    sc, a = problem.scaled(), problem.pcsa / CM2
    s0 = float(np.max(sol.stress))

    def f(x):
        return float(np.sum((x / (a * s0)) ** 3))

    ref = minimize(
        f,
        solve(build_problem(paths, task_postures[name])).forces,
        method="SLSQP",
        bounds=[(0, None)] * len(a),
        constraints=[{"type": "eq", "fun": lambda x: sc.R @ x - sc.d}],
        options={"ftol": 1e-14, "maxiter": 2000},
    )
    # SLSQP often ends with "positive directional derivative" at the limit of its precision:
    # what counts is that its point is feasible and no better than ours
    assert np.max(np.abs(sc.R @ ref.x - sc.d)) <= 1e-6 * max(1.0, np.abs(sc.d).max())
    assert ref.x.min() >= -1e-9
    assert sol.objective <= problem.criterion.value(ref.x, a) * (1 + 1e-6)
    np.testing.assert_allclose(sol.forces, ref.x, atol=1e-3 * max(1.0, sol.forces.max()))


def _smallest_cap_by_bisection(problem) -> float:
    """The smallest stress cap t [N/cm^2] under which NNLS still balances the load."""
    sc, a = problem.scaled(), problem.pcsa / CM2
    lo, hi = 0.0, 10_000.0
    for _ in range(80):
        t = 0.5 * (lo + hi)
        res = lsq_linear(sc.R, sc.d, bounds=(np.zeros(len(a)), t * a), method="bvls", tol=1e-14)
        ok = np.max(np.abs(sc.R @ res.x - sc.d)) <= 1e-9 * max(1.0, np.abs(sc.d).max() / 1e3)
        lo, hi = (lo, t) if ok else (t, hi)
    return hi


@pytest.mark.parametrize("name", fl.available("postures"))
def test_min_max_stress_is_the_smallest_largest_stress(paths, task_postures, name):
    posture = task_postures[name]
    mm = solve(build_problem(paths, posture, criterion="min-max-stress"))
    t = float(np.max(mm.stress))
    assert t == pytest.approx(_smallest_cap_by_bisection(mm.problem), rel=1e-6)
    assert mm.objective == pytest.approx(t, rel=1e-12)
    for other in ("squared-stress", "cubed-stress", "squared-force"):
        sol = solve(build_problem(paths, posture, criterion=other))
        assert t <= float(np.max(sol.stress)) * (1 + 1e-9), other


def test_criterion_names():
    assert get_criterion("stress2").name == "squared-stress"  # the earlier name still works
    assert get_criterion("power:3").name == "cubed-stress"
    assert get_criterion("power:4.5").power == 4.5
    with pytest.raises(UnknownName, match="power:P"):
        get_criterion("cubic")
    with pytest.raises(InvalidValue, match=r"\(1, 10\]"):
        get_criterion("power:0.5")
    with pytest.raises(InvalidValue, match="quadratic criteria"):
        fl.posture_solver(
            fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons()),
            posture=fl.load_posture("key-pinch"),
            criterion="cubed-stress",
        )


@pytest.mark.parametrize("name", fl.available("postures"))
def test_compare_criteria_on_every_posture(name, capsys, tmp_path):
    import json

    from fivelink.cli import main

    assert main(["compare-criteria", name, "--json", "-o", str(tmp_path / "c.png")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["criteria"]) == {
        "squared-stress",
        "cubed-stress",
        "min-max-stress",
        "squared-force",
    }
    worst = {c: v["max_stress_N_per_cm2"] for c, v in doc["criteria"].items()}
    assert worst["min-max-stress"] <= min(worst.values()) * (1 + 1e-9)
    assert (tmp_path / "c.png").stat().st_size > 1000


def test_a_registered_criterion_is_a_choice_and_solves_through_the_registry(paths, task_postures):
    """A new criterion is one registered object: the lookup, the CLI's choices and the solve
    dispatch (by ``quadratic`` and its own ``solve``, no type tests) take it from the registry.
    Here a quadratic one, weights 1/(2 A^2): the squared-stress optimum, scaled weights; and
    a non-quadratic one whose own solve is called."""
    import dataclasses

    from fivelink.criteria import CRITERIA, SquaredStress, register
    from fivelink.criteria.registry import _RANKS

    @dataclasses.dataclass(frozen=True)
    class HalfStress(SquaredStress):
        name: str = "half-stress"

        def weights(self, pcsa_cm2):
            return 0.5 / np.asarray(pcsa_cm2, dtype=float) ** 2

    calls = []

    @dataclasses.dataclass(frozen=True)
    class Delegating(SquaredStress):
        name: str = "delegating"
        quadratic: bool = False

        def solve(self, problem, solve_qp, check_feasible):
            calls.append(problem.posture)
            check_feasible(problem)
            return solve_qp(dataclasses.replace(problem, criterion=SquaredStress()), "exact")

    try:
        register(HalfStress(), rank=10)
        register(Delegating(), rank=11)
        assert list(CRITERIA)[-2:] == ["half-stress", "delegating"]
        assert get_criterion("half-stress").weights(np.array([2.0]))[0] == 0.125
        posture = task_postures["key-pinch"]
        ref = solve(build_problem(paths, posture)).forces
        half = solve(build_problem(paths, posture, criterion="half-stress"))
        np.testing.assert_allclose(half.forces, ref, atol=1e-9, rtol=0)
        deleg = solve(build_problem(paths, posture, criterion="delegating"))
        assert calls == ["key-pinch"] and np.allclose(deleg.forces, ref, atol=1e-12)
        from fivelink.cli.args import criterion_name

        assert criterion_name("half-stress") == "half-stress"
    finally:
        for name in ("half-stress", "delegating"):
            CRITERIA.pop(name, None)
            _RANKS.pop(name, None)
    with pytest.raises(UnknownName, match="Available"):
        get_criterion("half-stress")


@pytest.mark.parametrize("name", ["squared-stress", "squared-force", "min-max-stress", "power:2.5"])
def test_the_solve_report_names_the_criterion_it_minimized(name, capsys):
    from fivelink.cli import main

    assert main(["solve", "key-pinch", "--criterion", name]) == 0
    crit = get_criterion(name)
    assert f"Muscle forces ({crit.name}, minimizing: {crit.description})" in capsys.readouterr().out


def test_the_batch_kernels_refusal_lists_the_registered_quadratic_criteria(paths, task_postures):
    from fivelink.batch import solve_batch
    from fivelink.criteria import CRITERIA

    posture = task_postures["key-pinch"]
    with pytest.raises(InvalidValue, match="quadratic criteria") as err:
        solve_batch(paths, posture.q[None], posture=posture, criterion="cubed-stress")
    quadratic = [n for n, c in CRITERIA.items() if c.quadratic]
    assert f"({', '.join(quadratic)})" in str(err.value) and len(quadratic) >= 2
