"""`fivelink cmc arms`: the muscles' moment arms about the saddle's curvature axes (against
-dL/dtheta), the start's compliance (against a solved static equilibrium under a small pull),
and the saddle-orientation what-if (its axes exchanged)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from fivelink.cmc import build_cmc_model, equilibrium_start
from fivelink.cmc.arms import _angles, curvature_axes, muscle_arms, net_wrench, start_stiffness
from fivelink.cmc.check import surface_shape
from fivelink.cmc.sim import MM


@pytest.fixture(scope="module")
def model():
    return build_cmc_model()


@pytest.fixture(scope="module")
def arms(model):
    return muscle_arms(model)


def test_saddle_axis_moment_arms_are_minus_dl_dtheta(model, arms):
    """Each muscle's arm about each curvature axis equals -dL/dtheta of its elements (mean)
    when the MC1 turns about that axis (virtual work, central differences)."""
    start = equilibrium_start(model)
    nl = len(model.ligaments)
    h = 1e-6
    for name, (point, d) in curvature_axes(model).items():

        def lengths(theta, point=point, d=d):
            turn = Rotation.from_rotvec(theta * d).as_matrix()
            rot = turn @ start.rotation
            pos = point + turn @ (start.position - point)
            return model.lines(rot, pos)[2][nl:]

        dl = (lengths(h) - lengths(-h)) / (2 * h)
        key = "fe_arm_mm" if name == "flexion-extension" else "aa_arm_mm"
        for row in arms["muscles"]:
            idx = [k for k, e in enumerate(model.muscles) if e.group == row["muscle"]]
            assert row[key] == pytest.approx(-dl[idx].mean() / MM, abs=1e-6)


def test_the_compliance_predicts_a_small_pull(model, arms):
    """A small activation of FPB and of APB: the static equilibrium solved from the start
    turns the MC1 as the start's compliance predicts (to 3 %), so the signs the table reports
    are the model's: FPB extends, APB flexes and abducts, at small pulls."""
    start = equilibrium_start(model)
    c = np.linalg.inv(start_stiffness(model, start))
    zero = np.zeros(len(model.muscles))
    w0 = net_wrench(model, start, np.zeros(6), zero)
    for muscle in ("FPB", "APB"):
        act = np.array([0.01 if e.group == muscle else 0.0 for e in model.muscles])
        pull = net_wrench(model, start, np.zeros(6), act) - w0
        want = _angles(start, (c @ pull)[3:])
        sol = least_squares(
            lambda x, act=act: net_wrench(model, start, x, act),
            np.zeros(6),
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        assert np.linalg.norm(sol.fun) < 1e-8
        got = _angles(start, sol.x[3:])
        np.testing.assert_allclose(got, want, rtol=0.03)
        row = next(r for r in arms["muscles"] if r["muscle"] == muscle)
        tension = np.linalg.norm(pull[:3])  # the pull's force [N]: its elements near-parallel
        assert np.degrees(want[0]) == pytest.approx(row["flexion_deg_per_N"] * tension, rel=0.02)
    rows = {r["muscle"]: r for r in arms["muscles"]}
    assert rows["FPB"]["flexion_deg_per_N"] < 0 < rows["FPB"]["fe_arm_mm"]
    assert rows["APB"]["flexion_deg_per_N"] > 0 and rows["APB"]["abduction_deg_per_N"] > 0
    assert -1.0 < arms["coupling"] < 1.0


def test_the_orientation_what_if_exchanges_the_saddles_axes(model):
    """`--trapezium-convex abduction-adduction`: the same radii along exchanged directions;
    its F/E axis passes through the default's A/A centre of curvature and vice versa."""
    turned = build_cmc_model(trapezium_convex="abduction-adduction")
    a, b = curvature_axes(model), curvature_axes(turned)
    np.testing.assert_allclose(a["flexion-extension"][0], b["abduction-adduction"][0], atol=1e-12)
    np.testing.assert_allclose(a["abduction-adduction"][0], b["flexion-extension"][0], atol=1e-12)
    for fe in (a, b):  # the F/E axis is the five-link model's cmc_fe direction (+z) either way
        assert fe["flexion-extension"][1][2] > 0.99
    for m, convex_axis in ((model, 0), (turned, 2)):  # the trapezium's convex direction: x or z
        shape = surface_shape(m.meshes["trapezium_cartilage"])
        convex = next(p for p in shape["principal"] if p["convex"])
        assert convex["radius_mm"] == pytest.approx(7.0, rel=0.01)
        assert abs(convex["direction"][convex_axis]) > 0.9


def test_cmc_arms_command(capsys):
    from fivelink.cli import main

    assert main(["cmc", "arms", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["muscle"] for r in doc["muscles"]][:2] == ["AD", "APB"]
    assert all(r["smutz1998"] for r in doc["muscles"])  # each muscle's role beside its arms
    assert main(["cmc", "arms", "--markdown"]) == 0
    assert "| FPB |" in capsys.readouterr().out
    assert main(["cmc", "arms", "--trapezium-convex", "sideways"]) == 1
    err = capsys.readouterr().err
    assert "flexion-extension" in err and "Traceback" not in err


def test_the_rest_floor_keeps_every_muscle_at_or_beyond_its_rest_length(model):
    """`--muscle-floor rest`: eq. 12 gives each muscle at least its passive force at zero
    strain (6.5 % F_max), so at the reference no muscle is shorter than its rest length and
    the paper's single strain starts where the two-strain reading's active law does; the
    default's floor is 0.1 % F_max (those muscles ~48 % short of it)."""
    from fivelink.cmc import muscle as hill

    rest = build_cmc_model(muscle_floor="rest")
    at0 = rest.data["muscles"]["passive_at_zero"]
    nl = len(rest.ligaments)
    for m, share in ((model, 1e-3), (rest, at0)):
        start = equilibrium_start(m)
        f = start.element_forces[nl:]
        assert np.all(f >= share * m.f_max * (1 - 1e-12))
        strain = hill.strain_for_passive(f, m.c1, m.c2)  # at the reference [-]
        if m is rest:
            assert strain.min() >= -1e-9 and start.seated and start.residual_force_n < 1e-9
            np.testing.assert_allclose(
                m.muscle_optimal - start.muscle_ref, strain * m.muscle_length, atol=1e-12
            )
        else:
            assert strain.min() < -0.4


def test_the_new_what_ifs_help_lists_their_registries(capsys):
    """`--trapezium-convex` and `--muscle-floor` list exactly their registries' names in the
    help; a bad name is one error line naming the valid ones."""
    from fivelink.cli import main
    from fivelink.cmc.saddle import CONVEX_ALONG
    from fivelink.cmc.whatif import MUSCLE_FLOORS

    with pytest.raises(SystemExit):
        main(["cmc", "check", "-h"])
    out = capsys.readouterr().out
    assert "{" + ",".join(CONVEX_ALONG) + "}" in out and "{" + ",".join(MUSCLE_FLOORS) + "}" in out
    assert main(["cmc", "check", "--muscle-floor", "none"]) == 1
    err = capsys.readouterr().err
    assert "valid: numerical, rest" in err and len(err.splitlines()) == 1
