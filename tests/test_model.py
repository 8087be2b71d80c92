"""The Pinocchio chain against the paper's concatenated rotations (eq. 1-4)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings

import fivelink as fl
from fivelink.exceptions import AngleOutOfRange, InvalidValue, UnknownName
from fivelink.model import body_placements, check_q, dof_axes, point_in_world
from fivelink.spec import BODY_NAMES, JOINT_NAMES
from fivelink.units import DEG

from .conftest import postures_in_range

SKEL = fl.load_skeleton()


def _axis_rot_row(point: np.ndarray, u: np.ndarray, angle: float) -> np.ndarray:
    """[axis] [Rot] [axis]^-1 for the paper's ROW-vector convention P' = P T (P = [x y z 1]):
    a rotation by ``angle`` about the line through ``point`` along ``u``. [axis] translates to
    the point and turns x onto the axis; [Rot] is the rotation about x."""
    u = u / np.linalg.norm(u)
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e2 = np.cross(u, helper)
    e2 /= np.linalg.norm(e2)
    e3 = np.cross(u, e2)
    frame = np.eye(4)  # row convention: rows are the new axes, last row the origin
    frame[:3, :3] = np.vstack([u, e2, e3])
    frame[3, :3] = point
    c, s = np.cos(angle), np.sin(angle)
    rox = np.eye(4)
    rox[1:3, 1:3] = [[c, s], [-s, c]]  # row-vector rotation about x
    return np.linalg.inv(frame) @ rox @ frame


def paper_transforms(skel, q):
    """[T1], [T2], [T3] of eq. (2)-(4), read with row vectors: in ``A * B`` A acts first.

    T1 = [A-A][F-E] of the CMC, T2 = [A-A][F-E] of the MP * T1, T3 = [F-E] of the IP * T2.
    """
    m = [_axis_rot_row(j.point, j.direction, a) for j, a in zip(skel.joints, q, strict=True)]
    t1 = m[1] @ m[0]
    t2 = m[3] @ m[2] @ t1
    t3 = m[4] @ t2
    return {"metacarpal": t1, "proximal_phalanx": t2, "distal_phalanx": t3}


@settings(max_examples=200, deadline=None)
@given(q=postures_in_range(SKEL))
def test_placements_equal_paper_concatenated_rotations(q):
    thumb = fl.build_thumb_model(SKEL)
    placements = body_placements(thumb, q)
    rng = np.random.default_rng(0)
    for body, t_row in paper_transforms(SKEL, q).items():
        for p_ref in rng.normal(scale=0.05, size=(3, 3)):
            expected = (np.append(p_ref, 1.0) @ t_row)[:3]
            got = point_in_world(thumb, placements, body, p_ref)
            np.testing.assert_allclose(got, expected, atol=1e-12, rtol=0)


def test_joint_names_and_order(thumb):
    names = [thumb.model.names[i] for i in range(1, thumb.model.njoints)]
    assert names == list(JOINT_NAMES)
    assert [thumb.model.parents[i] for i in range(1, 6)] == [0, 1, 2, 3, 4]
    for i in range(1, 6):
        assert thumb.model.joints[i].shortname() == "JointModelRevoluteUnaligned"


def test_axes_are_neither_orthogonal_nor_intersecting(skeleton):
    j = skeleton.joints
    for a, b in [(j[0], j[1]), (j[2], j[3])]:
        cross = np.cross(a.direction, b.direction)
        distance = abs((b.point - a.point) @ cross) / np.linalg.norm(cross)
        angle = np.degrees(np.arccos(abs(a.direction @ b.direction)))
        assert distance > 1e-3 or a.name == "mp_fe"  # CMC pair: ~11 mm apart
        assert angle < 89.0  # not orthogonal


def test_sign_convention_flexion_volar_abduction_radial(thumb, skeleton):
    tip = skeleton.landmarks["tip"].position
    base = point_in_world(thumb, body_placements(thumb, np.zeros(5)), "distal_phalanx", tip)
    for k, axis in [(0, 0), (2, 0), (4, 0), (1, 2), (3, 2)]:  # F/E -> +x, Ab/Ad -> +z
        q = np.zeros(5)
        q[k] = 5 * DEG
        moved = point_in_world(thumb, body_placements(thumb, q), "distal_phalanx", tip)
        assert moved[axis] - base[axis] > 0.5e-3, JOINT_NAMES[k]


def test_dof_axes_follow_the_chain(thumb):
    q = np.array([0.3, -0.2, 0.5, 0.1, 0.7])
    pts, dirs = dof_axes(thumb, body_placements(thumb, q))
    np.testing.assert_allclose(pts[0], SKEL.joints[0].point, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=1), 1.0, atol=1e-14)
    # the IP axis moves with the proximal phalanx
    assert np.linalg.norm(pts[4] - SKEL.joints[4].point) > 1e-3


def test_mp_axis_order_option():
    fe = fl.load_skeleton(mp_axis_order="fe_proximal")
    aa = fl.load_skeleton(mp_axis_order="aa_proximal")
    y_fe, y_aa_fe = fe.joint("mp_fe").point[1], fe.joint("mp_aa").point[1]
    y_aa_aa = aa.joint("mp_aa").point[1]
    assert y_aa_fe < y_fe < y_aa_aa  # +y is proximal
    with pytest.raises(UnknownName, match="fe_proximal"):
        fl.load_skeleton(mp_axis_order="sideways")


def test_angles_out_of_range_are_errors_unless_allowed(skeleton):
    with pytest.raises(AngleOutOfRange, match="cmc_fe=80 deg is outside its range"):
        fl.q_from_angles(skeleton, {"cmc_fe": 80}, degrees=True)
    q = fl.q_from_angles(skeleton, {"cmc_fe": 80}, degrees=True, allow_out_of_range=True)
    assert q[0] == pytest.approx(80 * DEG)
    with pytest.raises(InvalidValue, match="not a finite number"):
        check_q(skeleton, np.array([np.nan, 0, 0, 0, 0]))
    with pytest.raises(UnknownName, match="Available: cmc_aa"):
        fl.q_from_angles(skeleton, {"wrist": 1.0})


def test_bodies(thumb):
    names = [f.name for f in thumb.model.frames]
    for b in BODY_NAMES:
        assert b in names


def test_body_index_is_the_pinocchio_frame_parent(thumb, sph_thumb):
    for t in (thumb, sph_thumb):
        for body in t.bodies:
            frame = t.model.frames[t.model.getFrameId(body)]
            assert t.body_index(body) == frame.parentJoint
