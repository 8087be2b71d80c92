"""Joint reactions: free-body statics against Pinocchio's RNEA, zero hinge moments, J^T f."""

from __future__ import annotations

import numpy as np
import pytest

import fivelink as fl
from fivelink.model import body_placements
from fivelink.problem import build_problem
from fivelink.reactions import external_point_forces, joint_reactions
from fivelink.solvers import solve
from fivelink.statics import load_moments, load_moments_jacobian, rnea_transmitted_wrenches

SKEL = fl.load_skeleton()
THUMB = fl.build_thumb_model(SKEL)
PM = fl.compile_paths(THUMB, fl.load_tendons())
POSTURES = {n: fl.load_posture(n) for n in fl.available("postures")}
JOINT_OF_SURFACE = {"cmc": 1, "mp": 3, "ip": 5}  # pinocchio joint that carries the reaction


@pytest.fixture(scope="module", params=sorted(POSTURES))
def solved(request):
    sol = solve(build_problem(PM, POSTURES[request.param]))
    return sol, joint_reactions(PM, sol)


def test_reactions_equal_rnea(solved):
    sol, reactions = solved
    tau, wrenches = rnea_transmitted_wrenches(THUMB, sol.problem.q, external_point_forces(PM, sol))
    assert np.abs(tau).max() < 1e-12  # the muscles balance every hinge: RNEA needs no torque
    for name, r in reactions.items():
        w = wrenches[JOINT_OF_SURFACE[name]]
        np.testing.assert_allclose(w.linear, r.force, atol=1e-9)
        np.testing.assert_allclose(w.angular - np.cross(r.centre, w.linear), r.moment, atol=1e-12)


def test_reaction_moment_has_no_component_about_the_joint_hinges(solved):
    _, reactions = solved
    for r in reactions.values():
        scale = np.linalg.norm(r.moment) + np.linalg.norm(r.force) * 0.05
        assert np.all(np.abs(r.hinge_moments) <= 1e-9 * scale)


def test_compression_and_shear_decompose_the_force(solved):
    _, reactions = solved
    for r in reactions.values():
        assert np.allclose(r.frame.T @ r.frame, np.eye(3), atol=1e-12)
        assert np.hypot(r.compression, r.shear) == pytest.approx(np.linalg.norm(r.force), rel=1e-12)


def test_mp_and_ip_mostly_compressive(solved):
    _, reactions = solved
    for name in ("mp", "ip"):
        assert reactions[name].compression > reactions[name].shear


def test_load_moments_equal_jacobian_transpose():
    for posture in POSTURES.values():
        problem = build_problem(PM, posture)
        placements = body_placements(THUMB, problem.q)
        a = load_moments(THUMB, problem.applied, placements)
        b = load_moments_jacobian(THUMB, problem.q, problem.applied)
        np.testing.assert_allclose(a, b, atol=1e-14)
        np.testing.assert_allclose(a, problem.tau, atol=0)


def test_reactions_scale_with_the_load():
    for posture in POSTURES.values():
        r1 = joint_reactions(PM, solve(build_problem(PM, posture, load_n=10.0)))
        r2 = joint_reactions(PM, solve(build_problem(PM, posture, load_n=20.0)))
        for name in r1:
            np.testing.assert_allclose(r2[name].force, 2 * r1[name].force, rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(r2[name].moment, 2 * r1[name].moment, rtol=1e-9, atol=1e-12)
