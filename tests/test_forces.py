"""One set of force settings, validated once, and one builder of the force variables for the
QP (``build_problem``) and the C batch (``posture_solver``): the same checks, the same
numbers, the same errors on every path."""

from __future__ import annotations

import numpy as np
import pytest

import fivelink as fl
from fivelink.batch import posture_solver, solve_batch
from fivelink.cli import main
from fivelink.exceptions import InvalidValue, UnknownName
from fivelink.forces import ForceModel, ForceSettings
from fivelink.problem import build_problem
from fivelink.study import Scenario

BAD_SETTINGS = [
    ({"pcsa_scale": {"OPP": -1.0}}, InvalidValue, "kept fraction"),
    ({"pcsa_scale": {"OPP": 0.0}}, InvalidValue, "kept fraction"),
    ({"pcsa_scale": {"OPP": float("nan")}}, InvalidValue, "kept fraction"),
    ({"pcsa_scale": {"NOPE": 0.5}}, UnknownName, "Available"),
    ({"without": ["NOPE"]}, UnknownName, "Available"),
    ({"sigma_max": -3.0}, InvalidValue, "sigma_max"),
    ({"sigma_max": float("inf")}, InvalidValue, "sigma_max"),
    ({"pcsa_set": "nope"}, UnknownName, "Available"),
    ({"criterion": "nope"}, UnknownName, "Available"),
]


@pytest.mark.parametrize(("options", "error", "match"), BAD_SETTINGS)
def test_every_path_rejects_the_same_settings(paths, task_postures, options, error, match):
    posture = task_postures["key-pinch"]
    with pytest.raises(error, match=match):
        build_problem(paths, posture, **options)
    with pytest.raises(error, match=match):
        solve_batch(paths, posture.q[None], posture=posture, **options)
    with pytest.raises(error, match=match):
        fl.run_posture(paths, posture, **options)
    if "NOPE" not in str(options):  # names are checked against a model, values at once
        with pytest.raises(error, match=match):
            ForceSettings(**options)
        with pytest.raises(error, match=match):
            Scenario(**options)


def test_settings_or_separate_options_not_both(paths, task_postures):
    posture = task_postures["key-pinch"]
    fs = ForceSettings(without=("FPL",))
    with pytest.raises(InvalidValue, match="not both"):
        build_problem(paths, posture, settings=fs, sigma_max=30.0)
    with pytest.raises(InvalidValue, match="not both"):
        posture_solver(paths, posture=posture, settings=fs, without=("APB",))


def test_the_qp_and_the_batch_get_the_same_force_variables(paths, task_postures):
    """ForceModel.of feeds both: the problem's PCSA, bounds and weights are the kept columns
    of the batch solver's, bit for bit, and a removed muscle has bound 0 in the batch."""
    posture = task_postures["tip-pinch"]
    fs = ForceSettings(sigma_max=40.0, without=("EPB",), pcsa_scale={"FPB": 0.5})
    problem = build_problem(paths, posture, settings=fs)
    solver = posture_solver(paths, posture=posture, settings=fs)
    fm = ForceModel.of(paths, fs)
    keep = fm.keep
    assert problem.muscles == tuple(n for n in paths.names if n != "EPB")
    assert np.array_equal(problem.pcsa, fm.pcsa[keep])
    assert np.array_equal(problem.upper, fm.ub[keep])
    assert np.array_equal(problem.scaled().h, solver.h[keep])
    assert solver.ub[paths.names.index("EPB")] == 0.0
    fpb = paths.names.index("FPB")
    assert fm.pcsa[fpb] == 0.5 * paths.tendons[fpb].pcsa[fs.pcsa_set]
    # the same settings give the same forces on both paths
    rich = fl.solve(problem)
    one = solver(posture.q, 10.0)
    np.testing.assert_allclose(one.forces_N[keep], rich.forces, atol=1e-9, rtol=0)


def test_a_scenario_carries_its_settings(paths, task_postures):
    sc = Scenario(label="x", without=("FPL",), sigma_max=50.0, criterion="stress2")
    assert sc.settings == ForceSettings(without=("FPL",), sigma_max=50.0)
    assert sc.settings.crit.name == "squared-stress"
    posture = task_postures["key-pinch"]
    a = solve_batch(paths, posture.q[None], posture=posture, settings=sc.settings)
    b = solve_batch(paths, posture.q[None], posture=posture, without=("FPL",), sigma_max=50.0)
    assert np.array_equal(a.forces_N, b.forces_N)


@pytest.mark.parametrize("command", [["solve", "key-pinch"], ["sensitivity", "key-pinch"]])
def test_a_repeated_transfer_is_the_same_error_everywhere(command, capsys):
    code = main([*command, "--transfer", "opponensplasty-fds4", "--transfer",
                 "opponensplasty-fds4", "--samples" if command[0] == "sensitivity" else "--load",
                 "10"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 1
    assert err.strip() == "fivelink: error: --transfer opponensplasty-fds4 is given twice"


def test_a_scenario_is_a_label_model_edits_and_settings():
    import dataclasses

    names = [f.name for f in dataclasses.fields(Scenario)]
    assert names == ["label", "transfers", "axes", "settings", "friction", "passive"]
    sc = Scenario(label="x", without=["FPL"], pcsa_scale={"FPB": 0.5}, sigma_max=40.0)
    assert (sc.without, dict(sc.pcsa_scale), sc.sigma_max) == (("FPL",), {"FPB": 0.5}, 40.0)
    assert (sc.criterion, sc.pcsa_set) == ("squared-stress", "mobl")
    same = Scenario(label="x", settings=ForceSettings(without=("FPL",), pcsa_scale={"FPB": 0.5},
                                                      sigma_max=40.0))  # fmt: skip
    assert same == sc
    # replace edits the settings through the force options, validated again
    moved = dataclasses.replace(sc, without=("APB",))
    assert moved.settings.without == ("APB",) and moved.sigma_max == 40.0
    with pytest.raises(InvalidValue, match="PCSA scale of FPB"):
        dataclasses.replace(sc, pcsa_scale={"FPB": 2.0})
    with pytest.raises(TypeError, match="unexpected keyword argument 'withot'"):
        Scenario(withot=("FPL",))


def test_a_scenarios_criterion_object_reaches_the_contact_path(paths, task_postures):
    # friction (and passive moments) solve under the scenario's criterion object itself, not
    # a lookup of its name: an unregistered criterion works there as on the plain path
    from fivelink.criteria.registry import CRITERIA

    base = CRITERIA["squared-force"]

    class Unregistered:
        name, description, unit, quadratic = "unregistered", "squared force", base.unit, True

        def weights(self, pcsa_cm2):
            return base.weights(pcsa_cm2)

        def value(self, forces, pcsa_cm2):
            return base.value(forces, pcsa_cm2)

        def gradient(self, forces, pcsa_cm2):
            return base.gradient(forces, pcsa_cm2)

        def solve(self, *args, **kwargs):
            return base.solve(*args, **kwargs)

    crit = Unregistered()
    posture = task_postures["key-pinch"]
    for extras in ({}, {"friction": 0.3}):
        out = fl.solve_posture(paths, posture, scenario=Scenario("x", criterion=crit, **extras))
        assert out.ok and out.solution.problem.criterion is crit


def test_run_postures_shared_scenarios_keep_the_callers_options(paths, task_postures):
    # run_posture shares one scenario per options (an lru_cache): equal options of another
    # type (25 and 25.0) are not the same options, else one call's provenance depends on the
    # calls before it
    posture = task_postures["key-pinch"]
    for value in (25, 25.0, 25, 25.0):
        out = fl.run_posture(paths, posture, sigma_max=value)
        got = out.solution.problem.provenance["sigma_max_N_per_cm2"]
        assert type(got) is type(value)
