"""The spherical-CMC variant (interposition arthroplasty): a different number of DOFs through
the same code, with the same statics checks."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings

import fivelink as fl
from fivelink.cli import main
from fivelink.exceptions import DataFileError, InfeasibleLoad
from fivelink.model import body_placements, cmc_orientation, point_in_world
from fivelink.paths import moment_arms_geometric
from fivelink.problem import build_problem
from fivelink.reactions import external_point_forces, joint_reactions
from fivelink.resources import data_dir
from fivelink.solvers import SOLVERS, solve
from fivelink.spec import BALL_DOFS
from fivelink.statics import load_moments_jacobian, rnea_transmitted_wrenches

from .conftest import postures_in_range

SKEL = fl.load_skeleton("spherical-cmc")


def test_model_structure(sph_thumb):
    assert sph_thumb.dof_names == (*BALL_DOFS, "mp_fe", "mp_aa", "ip_fe")
    assert sph_thumb.model.nq == 7 and sph_thumb.model.nv == 6
    assert sph_thumb.model.joints[1].shortname() == "JointModelSpherical"
    np.testing.assert_allclose(SKEL.surfaces["cmc"].centre, SKEL.cmc_centre)


def test_metacarpal_pivots_about_the_centre_with_the_hinged_orientation(sph_thumb, task_postures):
    q = task_postures["tip-pinch"].q
    placements = body_placements(sph_thumb, q)
    np.testing.assert_allclose(placements[1].translation, SKEL.cmc_centre, atol=1e-15)
    np.testing.assert_allclose(placements[1].rotation, cmc_orientation(SKEL, q), atol=1e-12)
    p = np.array([0.0, -0.02, 0.004])
    expected = SKEL.cmc_centre + cmc_orientation(SKEL, q) @ (p - SKEL.cmc_centre)
    np.testing.assert_allclose(
        point_in_world(sph_thumb, placements, "metacarpal", p), expected, atol=1e-15
    )


@settings(max_examples=100, deadline=None)
@given(q=postures_in_range(SKEL))
def test_virtual_work_equals_geometry(sph_paths, q):
    _, vw = fl.lengths_and_moment_arms(sph_paths, q)
    assert vw.shape == (9, 6)
    np.testing.assert_allclose(vw * 1e3, moment_arms_geometric(sph_paths, q) * 1e3, atol=1e-6)


def test_ball_moment_arms_by_finite_rotations(sph_paths, task_postures, sph_thumb):
    """-dL/dw for a small world rotation w of everything distal of the ball, by differences."""
    q = task_postures["key-pinch"].q
    _, arms = fl.lengths_and_moment_arms(sph_paths, q)
    c, h = SKEL.cmc_centre, 1e-6
    base = [nf.length for nf in fl.node_forces(sph_paths, q)]
    for k in range(3):
        for sgn in (1, -1):
            rot = pin.exp3(sgn * h * np.eye(3)[k])
            lengths = []
            for f, nodes in zip(sph_paths.f_nodes, sph_paths.nodes, strict=True):
                pts = []
                for nd in nodes:
                    p = point_in_world(
                        sph_thumb, body_placements(sph_thumb, q), nd.body, nd.position
                    )
                    pts.append(c + rot @ (p - c) if sph_thumb.body_index(nd.body) >= 1 else p)
                lengths.append(float(f(np.ravel(pts))[0]))
            if sgn == 1:
                plus = np.array(lengths)
            else:
                minus = np.array(lengths)
        np.testing.assert_allclose(-(plus - minus) / (2 * h), arms[:, k], atol=1e-8)
    assert len(base) == 9


def test_four_postures_solve_or_say_why_and_statics_hold(task_postures, sph_paths, sph_thumb):
    for posture in task_postures.values():
        problem = build_problem(sph_paths, posture)
        try:
            sol = solve(problem)
        except InfeasibleLoad as exc:
            assert "unbalanced hinge(s)" in str(exc)
            continue
        assert sol.residual().shape == (6,) and np.abs(sol.residual()).max() <= 1e-9
        for s in SOLVERS[1:]:
            np.testing.assert_allclose(solve(problem, s).forces, sol.forces, atol=1e-6)
        np.testing.assert_allclose(
            load_moments_jacobian(sph_thumb, problem.q, problem.applied), problem.tau, atol=1e-14
        )
        reactions = joint_reactions(sph_paths, sol)
        tau, wrenches = rnea_transmitted_wrenches(
            sph_thumb, problem.q, external_point_forces(sph_paths, sol)
        )
        assert np.abs(tau).max() < 1e-12
        for name, r in reactions.items():
            w = wrenches[sph_thumb.surface_joint(name)]
            np.testing.assert_allclose(w.linear, r.force, atol=1e-9)
            np.testing.assert_allclose(
                w.angular - np.cross(r.centre, w.linear), r.moment, atol=1e-12
            )
            scale = np.linalg.norm(r.moment) + 0.05 * np.linalg.norm(r.force)
            assert np.all(np.abs(r.hinge_moments) <= 1e-9 * scale)
        assert reactions["cmc"].hinge_moments.shape == (3,)
        assert np.linalg.norm(reactions["cmc"].moment) < 1e-9  # a ball carries no moment


def test_cli_and_view_with_the_spherical_model(sph_paths, task_postures, tmp_path, capsys):
    assert main(["report", "--model", "spherical-cmc"]) == 0
    assert "Table 1" in capsys.readouterr().out
    # the ball joint balances key pinch only away from its task angles (README)
    argv = ["solve", "key-pinch", "--model", "spherical-cmc", "--angles", "cmc_fe=20,cmc_aa=5"]
    assert main([*argv, "--json"]) == 0
    import json

    doc = json.loads(capsys.readouterr().out)
    assert doc["dofs"] == ["cmc_x", "cmc_y", "cmc_z", "mp_fe", "mp_aa", "ip_fe"]
    assert set(doc["load_moments_Nmm"]) == set(doc["dofs"])
    from fivelink import run_posture
    from fivelink.view.scene import build_scene

    q = fl.q_from_angles(
        sph_paths.thumb.skeleton,
        {"cmc_fe": 20, "cmc_aa": 5},
        base=task_postures["key-pinch"].angles,
        degrees=True,
    )
    scene = build_scene(run_posture(sph_paths, task_postures["key-pinch"], q=q))
    assert "fivelink/axes/cmc_ball" in scene.items and "fivelink/axes/cmc_fe" not in scene.items


def test_centre_outside_the_bones_is_an_error(tmp_path, capsys):
    text = (data_dir("models") / "spherical-cmc.toml").read_text()
    (tmp_path / "hollister-ruhm.toml").write_text(
        (data_dir("models") / "hollister-ruhm.toml").read_text()
    )
    (tmp_path / "far.toml").write_text(
        text.replace("centre_mm = [27.49, 8.33, -23.6]", "centre_mm = [300.0, 8.33, -23.6]")
    )
    with pytest.raises(
        DataFileError, match="'cmc.centre_mm': the centre .* lies outside the bones' region"
    ):
        fl.load_skeleton(tmp_path / "far.toml")
    assert main(["report", "--model", str(tmp_path / "far.toml")]) == 1
    err = capsys.readouterr().err
    assert "lies outside the bones' region" in err and err.count("\n") == 1
