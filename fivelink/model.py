"""The Pinocchio model of the five-hinge thumb.

Glossary (Pinocchio style): ``oMi`` is the placement of joint frame i in the trapezium
("o", world) frame; ``data.oMi[k]`` for k = 1..5 is the frame of body ``BODY_NAMES[k]``.
Each joint frame sits on its hinge axis at the axis point and is parallel to the trapezium
frame at the reference posture, so a point fixed in body k with reference-posture coordinates
``p`` has local coordinates ``p - joints[k-1].point``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .exceptions import AngleOutOfRange, InvalidValue, UnknownName
from .spec import BODY_NAMES, JOINT_NAMES, Skeleton, body_index
from .units import DEG


@dataclass(frozen=True)
class ThumbModel:
    """A skeleton and the Pinocchio model built from it."""

    skeleton: Skeleton
    model: pin.Model

    def body_origin(self, body: str) -> np.ndarray:
        """Reference-posture position [m] of the origin of ``body``'s joint frame."""
        k = body_index(body)
        return np.zeros(3) if k == 0 else self.skeleton.joints[k - 1].point


def build_thumb_model(skeleton: Skeleton) -> ThumbModel:
    """Build the Pinocchio model: five ``RevoluteUnaligned`` joints in the paper's order
    (``cmc_fe, cmc_aa, mp_fe, mp_aa, ip_fe``), each about its own axis through its own point.

    The links are massless (zero inertia): the model is for statics, and gravity is off.
    """
    model = pin.Model()
    model.name = skeleton.name
    model.gravity = pin.Motion.Zero()
    model.addFrame(pin.Frame("trapezium", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    parent, previous = 0, np.zeros(3)
    for joint in skeleton.joints:
        placement = pin.SE3(np.eye(3), joint.point - previous)
        jid = model.addJoint(
            parent, pin.JointModelRevoluteUnaligned(joint.direction), placement, joint.name
        )
        model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
        model.addFrame(pin.Frame(joint.child, jid, jid, pin.SE3.Identity(), pin.FrameType.BODY))
        parent, previous = jid, joint.point
    model.lowerPositionLimit = skeleton.lower.copy()
    model.upperPositionLimit = skeleton.upper.copy()
    return ThumbModel(skeleton=skeleton, model=model)


def q_from_angles(
    skeleton: Skeleton,
    angles: Mapping[str, float] | None = None,
    *,
    base: Mapping[str, float] | None = None,
    degrees: bool = False,
    allow_out_of_range: bool = False,
) -> np.ndarray:
    """Configuration vector [rad] in ``JOINT_NAMES`` order from named angles.

    Args:
        skeleton: Gives the joint ranges.
        angles: Joint name -> angle; missing joints are taken from ``base`` (else 0).
        base: Angles to start from [rad] (e.g. a posture's).
        degrees: ``angles`` are in degrees.
        allow_out_of_range: Accept angles outside the joint ranges.

    Raises:
        UnknownName: a joint name that is not one of the five.
        InvalidValue: a NaN or infinite angle.
        AngleOutOfRange: an angle outside its range (unless allowed).
    """
    q = {j: 0.0 for j in JOINT_NAMES}
    if base:
        q.update(base)
    for name, value in (angles or {}).items():
        if name not in JOINT_NAMES:
            raise UnknownName("joint", name, JOINT_NAMES)
        q[name] = float(value) * (DEG if degrees else 1.0)
    vec = np.array([q[j] for j in JOINT_NAMES], dtype=float)
    check_q(skeleton, vec, allow_out_of_range=allow_out_of_range)
    return vec


def check_q(skeleton: Skeleton, q: np.ndarray, *, allow_out_of_range: bool = False) -> None:
    """Raise if ``q`` (shape (5,) or (N, 5), [rad]) is not finite or is out of range."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    if q.shape[-1] != len(JOINT_NAMES):
        raise InvalidValue(f"expected {len(JOINT_NAMES)} joint angles, got {q.shape[-1]}")
    bad = ~np.isfinite(q)
    if bad.any():
        j = int(np.argwhere(bad)[0][1])
        raise InvalidValue(f"joint angle {JOINT_NAMES[j]} is {q[bad][0]} (not a finite number)")
    if allow_out_of_range:
        return
    lo, hi = skeleton.lower, skeleton.upper
    out = (q < lo - 1e-12) | (q > hi + 1e-12)
    if out.any():
        row, j = (int(v) for v in np.argwhere(out)[0])
        raise AngleOutOfRange(JOINT_NAMES[j], q[row, j] / DEG, lo[j] / DEG, hi[j] / DEG)


def body_placements(thumb: ThumbModel, q: np.ndarray) -> list[pin.SE3]:
    """Placement of every body frame in the trapezium frame, in ``BODY_NAMES`` order."""
    data = thumb.model.createData()
    pin.forwardKinematics(thumb.model, data, np.asarray(q, dtype=float))
    return [data.oMi[k].copy() for k in range(len(BODY_NAMES))]


def point_in_world(
    thumb: ThumbModel, placements: list[pin.SE3], body: str, p_ref: np.ndarray
) -> np.ndarray:
    """World position [m] of a point fixed in ``body`` given at the reference posture."""
    k = body_index(body)
    return placements[k].act(np.asarray(p_ref, dtype=float) - thumb.body_origin(body))


def hinge_axes(thumb: ThumbModel, placements: list[pin.SE3]) -> tuple[np.ndarray, np.ndarray]:
    """World points (5, 3) [m] and unit directions (5, 3) of the five hinge axes."""
    pts = np.array([placements[k + 1].translation for k in range(len(JOINT_NAMES))])
    dirs = np.array(
        [placements[k + 1].rotation @ j.direction for k, j in enumerate(thumb.skeleton.joints)]
    )
    return pts, dirs


def joint_id(thumb: ThumbModel, name: str) -> int:
    """Pinocchio joint id of a hinge."""
    if name not in JOINT_NAMES:
        raise UnknownName("joint", name, JOINT_NAMES)
    return thumb.model.getJointId(name)


def axis_pair_geometry(skeleton: Skeleton) -> list[dict]:
    """For each pair of consecutive hinges: the angle between their axes [deg] (90 =
    orthogonal) and the length of their common normal [mm] (0 = intersecting)."""
    out = []
    for a, b in zip(skeleton.joints[:-1], skeleton.joints[1:], strict=True):
        cross = np.cross(a.direction, b.direction)
        sin = float(np.linalg.norm(cross))
        angle = float(np.degrees(np.arctan2(sin, float(a.direction @ b.direction))))
        if sin < 1e-12:
            gap = b.point - a.point
            distance = float(np.linalg.norm(gap - (gap @ a.direction) * a.direction))
        else:
            distance = float(abs((b.point - a.point) @ cross) / sin)
        out.append(
            {"pair": f"{a.name}-{b.name}", "angle_deg": angle, "common_normal_mm": distance * 1e3}
        )
    return out
