"""The one-call rich path (``solve_posture`` on the compiled kernel: evaluation, QP, bound
multipliers, reactions and their hinge moments in one C call) against the general path it
replaces (``build_problem`` -> ``solve`` with the active-set refinement -> ``joint_reactions``
from the Python maps): the same problem, forces, multipliers and reactions to round-off, the
same checks passing, and the same outcomes where the kernel does not solve."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import pytest

import fivelink as fl
from fivelink.exceptions import AngleOutOfRange, InvalidValue, PathGeometryError
from fivelink.model import check_q
from fivelink.problem import build_problem
from fivelink.reactions import joint_reactions
from fivelink.solvers import solve
from fivelink.spec import Posture

from .conftest import random_q

CASES = {
    "intact": {},
    "sigma-max": {"sigma_max": 25.0},
    "without": {"without": ("APB", "OPP")},
    "pcsa-scale": {"pcsa_scale": {"FPB": 0.5}},
}


def _general(pm, posture, q, sc):
    """The general path's solution and reactions (the refinement runs on every backend)."""
    problem = build_problem(
        pm, posture, q=q, load_n=10.0, settings=sc.settings, provenance=sc.provenance()
    )
    sol = solve(problem, "exact")
    return problem, sol, joint_reactions(pm, sol)


def _compare(pm, posture, q, kw):
    sc = fl.Scenario(label="custom", **kw)
    fast = fl.solve_posture(pm, posture, q=q, scenario=sc, load_n=10.0)
    problem, sol, rx = _general(pm, posture, q, sc)
    fp, fs = fast.solution.problem, fast.solution
    assert fs.refine_iterations == 0 and sol.refine_iterations >= 1
    # the same problem
    assert fp.muscles == problem.muscles and fp.removed == problem.removed
    for name in ("R", "tau", "pcsa", "upper", "lengths", "q"):
        np.testing.assert_array_equal(getattr(fp, name), getattr(problem, name), err_msg=name)
    np.testing.assert_array_equal(fp.applied.point, problem.applied.point)
    np.testing.assert_array_equal(fp.applied.force, problem.applied.force)
    assert {**fp.provenance} == {**problem.provenance}
    # the same solution, to round-off, and the general checks pass on the kernel's record
    scale = max(1.0, float(np.max(sol.forces)))
    np.testing.assert_allclose(fs.forces, sol.forces, rtol=0, atol=1e-10 * scale)
    lam_scale = max(1.0, float(np.max(np.abs(sol.lam))))
    np.testing.assert_allclose(fs.lam, sol.lam, rtol=0, atol=1e-8 * lam_scale)
    g_scale = max(1.0, float(np.max(np.abs(sol.mu))), float(np.max(np.abs(sol.nu))))
    np.testing.assert_allclose(fs.mu, sol.mu, rtol=0, atol=1e-8 * g_scale)
    np.testing.assert_allclose(fs.nu, sol.nu, rtol=0, atol=1e-8 * g_scale)
    assert np.all(fs.mu >= 0) and np.all(fs.nu >= 0)
    fs.check()
    # the same reactions; their moments about the joint's own hinges vanish
    for name, r in rx.items():
        f = fast.reactions[name]
        np.testing.assert_allclose(f.force, r.force, rtol=0, atol=1e-9 * scale)
        np.testing.assert_allclose(f.moment, r.moment, rtol=0, atol=1e-12 * scale)
        np.testing.assert_array_equal(f.centre, r.centre)
        np.testing.assert_array_equal(f.frame, r.frame)
        assert f.hinge_moments.shape == r.hinge_moments.shape
        np.testing.assert_allclose(f.hinge_moments, 0.0, atol=1e-12 * scale)
        np.testing.assert_allclose(f.hinge_moments, r.hinge_moments, atol=1e-12 * scale)
    # run_posture is this path too
    same = fl.run_posture(pm, posture, q=q, **kw)
    np.testing.assert_array_equal(same.solution.forces, fs.forces)
    return fast


@pytest.mark.parametrize("case", CASES)
def test_rich_path_is_the_general_path(paths, task_postures, skeleton, case):
    kw = CASES[case]
    rng = np.random.default_rng(11)
    solved = 0
    for posture in task_postures.values():
        for q in [posture.q, *random_q(skeleton, rng, 6)]:
            try:
                _general(paths, posture, q, fl.Scenario(**kw))
            except (fl.InfeasibleLoad, PathGeometryError) as exc:
                # where the general path cannot solve, the rich path says the same
                with pytest.raises(type(exc)) as got:
                    fl.run_posture(paths, posture, q=q, **kw)
                assert str(got.value) == str(exc)
                continue
            _compare(paths, posture, q, kw)
            solved += 1
    assert solved >= 8


def test_rich_path_on_a_spherical_cmc(sph_paths, sph_skeleton):
    # six equilibrium DOFs: the ball's three rows belong to the CMC's reaction
    posture = fl.load_posture("wide-grasp", skeleton=sph_skeleton)  # the one it balances
    fast = _compare(sph_paths, posture, posture.q, {})
    assert fast.reactions["cmc"].hinge_moments.shape == (3,)


def test_outcomes_are_their_own_and_read_only(paths, task_postures):
    posture = task_postures["key-pinch"]
    first = fl.run_posture(paths, posture)
    forces = first.solution.forces.copy()
    cmc = first.reactions["cmc"].force.copy()
    fl.run_posture(paths, posture, load_n=50.0)  # the kernel's buffers are written again
    np.testing.assert_array_equal(first.solution.forces, forces)
    np.testing.assert_array_equal(first.reactions["cmc"].force, cmc)
    with pytest.raises(ValueError, match="read-only"):
        first.solution.problem.lengths[0] = 0.0


@pytest.mark.parametrize(
    "change",
    ["none", "copy", "one angle", "-0.0 for 0.0", "nan"],
)
def test_angles_overridden_as_array_equal_says(paths, task_postures, change):
    # the provenance's angles_overridden compares the posture's own values without
    # np.array_equal (a tenth its time): the same verdict for every kind of q
    from fivelink.forces import ForceSettings
    from fivelink.problem import checked_inputs

    posture = task_postures["key-pinch"]
    q = {
        "none": None,
        "copy": posture.q,
        "one angle": posture.q + np.array([0, 0, 1e-15, 0, 0]),
        "-0.0 for 0.0": np.where(posture.q == 0, -0.0, posture.q),
        "nan": np.where(np.arange(5) == 1, np.nan, posture.q),
    }[change]
    _, _, overridden = checked_inputs(paths, posture, q, 10.0, ForceSettings(), check_angles=False)
    assert overridden is (q is not None and not np.array_equal(q, posture.q))


def test_a_postures_angles_are_shared_read_only_and_copied_for_the_caller(task_postures):
    posture = task_postures["key-pinch"]
    shared = posture.q_readonly
    assert shared is posture.q_readonly and not shared.flags.writeable
    mine = posture.q
    mine[0] += 1.0  # the caller's copy: the posture keeps its angles
    assert posture.q[0] == shared[0] != mine[0]
    assert posture.q_values == tuple(shared.tolist())


def test_rich_path_from_threads(paths, task_postures):
    # each thread has its own kernel buffers: results equal the single-threaded ones
    names = list(task_postures)
    want = {n: fl.run_posture(paths, task_postures[n]).forces() for n in names}
    got: dict[str, list] = {n: [] for n in names}
    errors: list[BaseException] = []

    def work(n):
        try:
            for _ in range(50):
                got[n].append(fl.run_posture(paths, task_postures[n]).forces())
        except BaseException as exc:  # noqa: BLE001 (reported below)
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(n,)) for n in names]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for n in names:
        assert all(f == want[n] for f in got[n])


def test_the_kernel_checks_angles_by_check_qs_rule(paths, task_postures, skeleton):
    # the rich path leaves the angles to the kernel (RANGE_SLACK): the same verdicts and the
    # same errors as fivelink.model.check_q
    posture = task_postures["key-pinch"]
    hi = skeleton.upper[0]
    for delta, ok in ((0.5e-12, True), (3e-12, False)):
        q = posture.q.copy()
        q[0] = hi + delta
        try:
            check_q(skeleton, q)
            want = None
        except AngleOutOfRange as exc:
            want = str(exc)
        assert (want is None) == ok
        if ok:
            assert fl.run_posture(paths, posture, q=q, allow_out_of_range=False).ok
        else:
            with pytest.raises(AngleOutOfRange) as got:
                fl.run_posture(paths, posture, q=q)
            assert str(got.value) == want
            assert fl.run_posture(paths, posture, q=q, allow_out_of_range=True).ok
    q = posture.q.copy()
    q[2] = np.nan
    with pytest.raises(InvalidValue, match="mp_fe is nan"):
        fl.run_posture(paths, posture, q=q)
    with pytest.raises(InvalidValue, match="expected 5 joint angles"):
        fl.run_posture(paths, posture, q=np.zeros(4))


def test_a_problem_keeps_its_own_angles(paths, task_postures):
    # the caller's array is not the problem's: changing it later changes no outcome
    posture = task_postures["key-pinch"]
    for solver in ("exact", "osqp"):
        q = posture.q + 0.01
        out = fl.run_posture(paths, posture, q=q, solver=solver)
        want = q.copy()
        q[0] = 0.0
        np.testing.assert_array_equal(out.solution.problem.q, want)
        assert not out.solution.problem.q.flags.writeable


@pytest.mark.parametrize("shape", [(1, 5), (4,), (6,), ()])
def test_angles_of_another_shape_are_one_error(paths, task_postures, shape):
    posture = task_postures["key-pinch"]
    q = np.resize(posture.q, shape) if shape else np.float64(0.1)
    for solver in ("exact", "osqp"):
        with pytest.raises(InvalidValue, match=r"expected 5 joint angles, shape \(5,\)"):
            fl.run_posture(paths, posture, q=q, solver=solver)
        with pytest.raises(InvalidValue, match=r"expected 5 joint angles"):
            build_problem(paths, posture, q=q)


def test_solved_and_unsolved_outcomes_carry_their_provenance(paths, task_postures):
    posture = task_postures["key-pinch"]
    out = fl.run_posture(paths, posture, without=["APL"], pcsa_scale={"FPB": 0.5})
    assert out.provenance is out.solution.problem.provenance
    assert out.provenance["without"] == ["APL"] and out.provenance["pcsa_scale"] == {"FPB": 0.5}
    general = build_problem(paths, posture, without=["APL"], pcsa_scale={"FPB": 0.5})
    assert general.provenance["without"] == ["APL"]
    assert general.provenance["pcsa_scale"] == {"FPB": 0.5}
    # run_report: a load no forces balance is an outcome of the same scenario
    report = fl.run_report(paths, [posture], without=["APL"], sigma_max=5.0)
    unsolved = report["key-pinch"]
    assert not unsolved.ok and unsolved.scenario == "custom"
    assert unsolved.provenance["without"] == ["APL"]


def test_without_as_one_string_is_an_error(paths, task_postures):
    with pytest.raises(InvalidValue, match="sequence of muscle names, got 'APL'"):
        fl.run_posture(paths, task_postures["key-pinch"], without="APL")


def test_records_pickle_and_copy_with_their_checks(skeleton, task_postures):
    import copy
    import pickle

    posture = task_postures["wide-grasp"]
    for again in (pickle.loads(pickle.dumps(posture)), copy.deepcopy(posture)):
        assert dict(again.angles) == dict(posture.angles) and again.path == posture.path
        np.testing.assert_array_equal(again.load.direction, posture.load.direction)
        assert not again.load.point.flags.writeable
        with pytest.raises(TypeError):
            again.angles["ip_fe"] = 0.0  # still a read-only mapping
    sk = pickle.loads(pickle.dumps(skeleton))
    assert [j.name for j in sk.joints] == [j.name for j in skeleton.joints]
    assert not sk.joints[0].point.flags.writeable


@dataclass(frozen=True, kw_only=True)
class NotedPosture(Posture):
    """A user's record on a spec record: keyword-only fields of its own."""

    note: str = ""


def test_a_keyword_only_subclass_of_a_record_pickles(task_postures):
    import pickle

    p = task_postures["key-pinch"]
    noted = NotedPosture(name=p.name, angles=p.angles, load=p.load, note="mine")
    again = pickle.loads(pickle.dumps(noted))
    assert type(again) is NotedPosture and again.note == "mine"
    assert dict(again.angles) == dict(p.angles) and not again.load.point.flags.writeable


def test_records_with_arrays_compare_by_value(task_postures):
    # the dataclass's == compared tuples holding arrays: two loads of one posture raised
    import dataclasses

    a, b = fl.load_posture("key-pinch"), fl.load_posture("key-pinch")
    assert a == b and a != task_postures["tip-pinch"]
    assert [task_postures["tip-pinch"], b].index(a) == 1
    assert fl.load_skeleton() == fl.load_skeleton() != fl.load_skeleton("spherical-cmc")
    assert fl.load_tendons() == fl.load_tendons()
    moved = dataclasses.replace(a.load, point=a.load.point + 1e-9)
    assert moved != a.load and dataclasses.replace(a, load=moved) != a
