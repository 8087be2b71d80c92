"""Moment arms: virtual work against geometry, finite differences, smoothness, signs."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings

import fivelink as fl
from fivelink.exceptions import PathGeometryError
from fivelink.kernel.layout import pack_geometry
from fivelink.kernel.symbolic import joint_geometry, poe_transforms
from fivelink.model import body_placements, dof_axes, point_in_world
from fivelink.paths import (
    lengths_and_moment_arms,
    moment_arms_batch,
    moment_arms_geometric,
    node_forces,
)
from fivelink.spec import JOINT_NAMES, MUSCLE_NAMES
from fivelink.units import DEG, MM

from .conftest import postures_in_range, random_q

SKEL = fl.load_skeleton()


@settings(max_examples=250, deadline=None)
@given(q=postures_in_range(SKEL))
def test_virtual_work_equals_geometry(paths, q):
    _, vw = lengths_and_moment_arms(paths, q)
    geo = moment_arms_geometric(paths, q)
    np.testing.assert_allclose(vw / MM, geo / MM, atol=1e-6, rtol=0)


def test_virtual_work_equals_finite_differences(paths, skeleton):
    rng = np.random.default_rng(1)
    h = 1e-6
    for q in random_q(skeleton, rng, 20):
        _, arms = lengths_and_moment_arms(paths, q)
        for j in range(5):
            dq = np.zeros(5)
            dq[j] = h
            lp, _ = lengths_and_moment_arms(paths, q + dq, allow_out_of_range=True)
            lm, _ = lengths_and_moment_arms(paths, q - dq, allow_out_of_range=True)
            np.testing.assert_allclose(-(lp - lm) / (2 * h) / MM, arms[:, j] / MM, atol=1e-5)


def test_poe_kinematics_equals_pinocchio(thumb, tendons):
    p0 = pack_geometry(thumb, tendons)
    qs, ps = ca.SX.sym("q", 5), ca.SX.sym("p", len(p0))
    pts, dirs, centre = joint_geometry(ps)
    tf = poe_transforms(thumb.spherical, pts, dirs, centre, qs, ca.SX.zeros(5))
    f = ca.Function("T", [qs, ps], [ca.vertcat(*[ca.vec(ca.horzcat(r, t)) for r, t in tf])])
    rng = np.random.default_rng(2)
    for q in random_q(thumb.skeleton, rng, 20):
        flat = np.asarray(f(q, p0)).reshape(-1, 12)
        for k, placement in enumerate(body_placements(thumb, q)):
            rt = flat[k].reshape(4, 3).T  # columns of [R | t]
            rot, trans = rt[:, :3], rt[:, 3]
            origin = thumb.body_origin(fl.BODY_NAMES[k])
            np.testing.assert_allclose(rot, placement.rotation, atol=1e-12)
            np.testing.assert_allclose(rot @ origin + trans, placement.translation, atol=1e-12)


def test_straight_muscles_line_of_action_where_it_crosses_the_hinge(paths, thumb, tendons):
    """For all-A muscles: r = ((p - a) x d) . u with p the distal end of the segment that
    crosses the hinge and d the unit vector toward its proximal end; nothing else."""
    rng = np.random.default_rng(3)
    straight = [t for t in tendons if t.pattern == "A"]
    assert {t.name for t in straight} == {"FPB", "OPP", "ADP", "APL", "APB", "FDI"}
    for q in random_q(thumb.skeleton, rng, 30):
        placements = body_placements(thumb, q)
        pts_axes, dirs = dof_axes(thumb, placements)
        _, vw = lengths_and_moment_arms(paths, q)
        for t in straight:
            i = paths.names.index(t.name)
            pts = t.blocks[0].points
            for j in range(5):
                expected = 0.0
                for a, b in zip(pts[:-1], pts[1:], strict=True):
                    pa, pb = t.point(a), t.point(b)
                    ka, kb = fl.BODY_NAMES.index(pa.body), fl.BODY_NAMES.index(pb.body)
                    if (ka > j) == (kb > j):
                        continue  # this segment does not cross hinge j
                    dist, prox = (pa, pb) if ka > kb else (pb, pa)
                    p = point_in_world(thumb, placements, dist.body, dist.position)
                    o = point_in_world(thumb, placements, prox.body, prox.position)
                    d = (o - p) / np.linalg.norm(o - p)
                    expected += np.cross(p - pts_axes[j], d) @ dirs[j]
                assert vw[i, j] == pytest.approx(expected, abs=1e-12), (t.name, JOINT_NAMES[j])


def test_node_forces_balance(paths, thumb):
    """A tendon path is in equilibrium with itself: its node forces sum to zero except at
    the two ends, where they are unit pulls along the path."""
    q = np.array([0.4, 0.1, 0.5, 0.05, 0.6])
    for nf, tendon in zip(node_forces(paths, q), paths.tendons, strict=True):
        assert np.linalg.norm(nf.forces.sum(axis=0)) < 1e-12
        names = [p.name for p in tendon.points]
        first = names.index(tendon.blocks[0].points[0])
        assert (
            np.linalg.norm(nf.forces[first]) == pytest.approx(1.0, abs=1e-9)
            or tendon.blocks[0].kind == "E"
        )


def test_batch_equals_single(paths, skeleton):
    rng = np.random.default_rng(4)
    qs = random_q(skeleton, rng, 64)
    lengths, arms = moment_arms_batch(paths, qs)
    assert lengths.shape == (64, 9) and arms.shape == (64, 9, 5)
    for k in (0, 17, 63):
        lk, rk = lengths_and_moment_arms(paths, qs[k])
        np.testing.assert_allclose(lengths[k], lk, atol=1e-15)
        np.testing.assert_allclose(arms[k], rk, atol=1e-15)


@pytest.mark.parametrize("joint", range(5))
def test_length_is_continuous_and_smooth_across_the_range(paths, skeleton, task_postures, joint):
    """Sweep each hinge over its whole range from every task posture: the length never
    jumps (its steps are bounded by the moment arm) and the moment arm has no kinks
    (its second difference is a smooth-function size, not a jump)."""
    lo, hi = skeleton.lower[joint], skeleton.upper[joint]
    grid = np.linspace(lo, hi, 801)
    step = grid[1] - grid[0]
    for posture in task_postures.values():
        qs = np.tile(posture.q, (grid.size, 1))
        qs[:, joint] = grid
        lengths, arms = moment_arms_batch(paths, qs)
        r = arms[:, :, joint]
        assert np.all(np.abs(np.diff(lengths, axis=0)) <= np.abs(r).max() * step * 1.01 + 1e-15)
        # slope of the moment arm [mm/rad] stays bounded and changes gradually, except
        # where a tendon lifts off (or touches) a W cylinder: a wrap is C1 in length, so its
        # moment arm is continuous but its slope may step there, and only there
        slope = np.diff(r, axis=0) / step / MM
        assert np.abs(slope).max() < 60.0
        kinks = np.argwhere(np.abs(np.diff(slope, axis=0)) >= 1.0)
        for k, i in kinks:
            assert _w_state(paths, qs[k]) != _w_state(paths, qs[k + 2]), (
                f"{paths.names[i]}: moment-arm kink at sample {k + 1} without a W lift-off"
            )


def _w_state(paths, q):
    """Per W block of every tendon: wrapped (True) or straight at posture q."""
    from fivelink.blocks import wrap_angle

    out = []
    for t, nf in zip(paths.tendons, fl.paths.node_forces(paths, q), strict=True):
        at = {p.name: nf.points[k] for k, p in enumerate(t.points)}
        for b in t.blocks:
            if b.kind == "W":
                out.append(
                    wrap_angle(at[b.points[0]], at[b.points[1]], *(at[a] for a in b.axis), b.radius)
                    > 0
                )
    return tuple(out)


#: Where the default data disagree with a role (moment arm below the roles file's 0.5 mm
#: in the role's sense), measured and reported by ``compare-paper``; any other disagreement,
#: or one of these disappearing, fails this test. APL's CMC abduction arm at key pinch fell
#: to +0.3 mm with the first-compartment correction (0.3).
KNOWN_ROLE_DEVIATIONS = {("key-pinch", "APL", "cmc_aa")}


def test_signs_match_published_roles(paths, task_postures):
    from fivelink.report.validation import load_roles

    roles = load_roles()
    assert set(roles.signs) == set(MUSCLE_NAMES)
    postures = {"reference": np.zeros(5)} | {n: p.q for n, p in task_postures.items()}
    assert set(postures) == {"reference", "key-pinch", "screwdriver", "tip-pinch", "wide-grasp"}
    deviations = set()
    for pname, q in postures.items():
        _, arms = lengths_and_moment_arms(paths, q)
        for muscle, signs in roles.signs.items():
            for joint, sign in signs.items():
                r = arms[paths.names.index(muscle), JOINT_NAMES.index(joint)] / MM
                if not sign * r > roles.min_arm_mm:
                    deviations.add((pname, muscle, joint))
                    assert sign * r > 0.0, f"{pname}: {muscle} about {joint} is {r:+.2f} mm"
    assert deviations == KNOWN_ROLE_DEVIATIONS


def test_muscles_cross_only_the_joints_they_span(paths):
    _, arms = lengths_and_moment_arms(paths, np.zeros(5))
    ip = JOINT_NAMES.index("ip_fe")
    for name in ("FPB", "EPB", "ADP", "APB", "OPP", "APL", "FDI"):
        assert arms[paths.names.index(name), ip] == 0.0
    for name in ("OPP", "APL", "FDI"):
        assert np.all(arms[paths.names.index(name), 2:] == 0.0)


def test_b_arc_that_no_longer_fits_is_an_error(tmp_path, thumb):
    (tmp_path / "BAD.toml").write_text(
        """
name = "BAD"
pattern = "B"
[pcsa_cm2]
jacobson-lieber = 1.0
ruhm = 1.0
[pcsa_source]
jacobson-lieber = "test"
ruhm = "test"
[[points]]
name = "a"
body = "proximal_phalanx"
position_mm = [8.0, -40.0, 0.0]
source = "test"
[[points]]
name = "b"
body = "proximal_phalanx"
position_mm = [8.0, -51.0, 0.0]
source = "test: 1 mm proximal of the IP axis, 8 mm volar"
[[points]]
name = "c"
body = "distal_phalanx"
position_mm = [8.0, -53.0, 0.0]
source = "test"
[[points]]
name = "d"
body = "distal_phalanx"
position_mm = [8.0, -64.0, 0.0]
source = "test"
[[blocks]]
kind = "B"
joint = "ip_fe"
points = ["b", "c"]
before = "a"
after = "d"
"""
    )
    pm = fl.compile_paths(thumb, fl.load_tendons(tmp_path))
    lengths_and_moment_arms(pm, np.array([0, 0, 0, 0, 5 * DEG]))
    with pytest.raises(PathGeometryError, match=r"BAD block 1 \(B over ip_fe.*ip_fe=60.0"):
        lengths_and_moment_arms(pm, np.array([0, 0, 0, 0, 60 * DEG]))
