"""The Pinocchio model of the five-hinge thumb.

Glossary (Pinocchio style): ``oMi`` is the placement of joint frame i in the trapezium
("o", world) frame; ``data.oMi[k]`` for k = 1..5 is the frame of body ``BODY_NAMES[k]``.
Each joint frame sits on its hinge axis at the axis point and is parallel to the trapezium
frame at the reference posture, so a point fixed in body k with reference-posture coordinates
``p`` has local coordinates ``p - joints[k-1].point``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pinocchio as pin
else:
    from ._lazy import pinocchio as pin

from .exceptions import AngleOutOfRange, InvalidValue, UnknownName
from .spec import BALL_DOFS, BODY_NAMES, JOINT_NAMES, SURFACE_HINGES, Skeleton
from .tolerances import RANGE_SLACK
from .units import DEG


@dataclass(frozen=True)
class ThumbModel:
    """A skeleton and the Pinocchio model built from it.

    Attributes:
        skeleton: The data.
        model: Pinocchio model. Five ``RevoluteUnaligned`` joints, or (spherical CMC) a
            ``Spherical`` joint followed by the three MP/IP hinges.
        bodies: Bodies present, in chain order; ``bodies[k]`` is moved by Pinocchio joint k.
        dof_names: The equilibrium DOFs, one moment equation each: the five hinges, or
            ``cmc_x, cmc_y, cmc_z`` (moments about the trapezium axes through the ball
            centre) and the MP and IP hinges.
    """

    skeleton: Skeleton
    bodies: tuple[str, ...] = BODY_NAMES
    dof_names: tuple[str, ...] = JOINT_NAMES

    @cached_property
    def model(self) -> pin.Model:
        """The Pinocchio model (built on first use: the compiled kernel does not need it)."""
        return _pinocchio_model(self.skeleton)

    @cached_property
    def data(self) -> pin.Data:
        """One Pinocchio Data per model, reused (not shared across threads)."""
        return self.model.createData()

    @property
    def spherical(self) -> bool:
        return self.skeleton.cmc_type == "spherical"

    def body_index(self, body: str) -> int:
        """Pinocchio joint id that carries ``body`` (0 = trapezium)."""
        if body not in self.bodies:
            raise UnknownName(f"body of model {self.skeleton.name}", body, self.bodies)
        return self.bodies.index(body)  # = the parent joint of the frame named ``body`` (tested)

    def body_origin(self, body: str) -> np.ndarray:
        """Reference-posture position [m] of the origin of ``body``'s joint frame."""
        k = self.body_index(body)
        if k == 0:
            return np.zeros(3)
        if self.spherical:
            if k == 1:
                assert self.skeleton.cmc_centre is not None  # a spherical CMC has a centre
                return self.skeleton.cmc_centre
            return self.skeleton.joints[k].point
        return self.skeleton.joints[k - 1].point

    def dof_body(self, dof: int) -> int:
        """Pinocchio joint id of the first body that DOF ``dof`` moves."""
        if self.spherical:
            return 1 if dof < 3 else dof - 1
        return dof + 1

    def surface_joint(self, surface: str) -> int:
        """Pinocchio joint id through which the proximal bone of ``surface`` carries the
        distal part (its reaction is RNEA's transmitted force there)."""
        return (
            1
            if surface == "cmc"
            else self.model.getJointId({"mp": "mp_fe", "ip": "ip_fe"}[surface])
        )

    def surface_dofs(self, surface: str) -> tuple[str, ...]:
        """The equilibrium DOFs of a physical joint (its reaction has no moment about them)."""
        if surface == "cmc":
            return BALL_DOFS if self.spherical else ("cmc_fe", "cmc_aa")
        return SURFACE_HINGES[surface]


def build_thumb_model(skeleton: Skeleton) -> ThumbModel:
    """The thumb model of a skeleton: five ``RevoluteUnaligned`` joints in the paper's order
    (``cmc_fe, cmc_aa, mp_fe, mp_aa, ip_fe``), each about its own axis through its own point;
    or, for a spherical CMC, a ``Spherical`` joint at the centre then the MP and IP hinges.
    The Pinocchio model itself is built on first use (``ThumbModel.model``)."""
    if skeleton.cmc_type == "spherical":
        bodies: tuple[str, ...] = (
            "trapezium",
            "metacarpal",
            "mp_link",
            "proximal_phalanx",
            "distal_phalanx",
        )
        dofs: tuple[str, ...] = (*BALL_DOFS, *JOINT_NAMES[2:])
    else:
        bodies, dofs = BODY_NAMES, tuple(JOINT_NAMES)
    return ThumbModel(skeleton=skeleton, bodies=bodies, dof_names=dofs)


def _pinocchio_model(skeleton: Skeleton) -> pin.Model:
    """The Pinocchio model; the links are massless (statics only) and gravity is off."""
    model = pin.Model()
    model.name = skeleton.name
    model.gravity = pin.Motion.Zero()
    model.addFrame(pin.Frame("trapezium", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))

    def add(parent, jmodel, point, previous, name, child):
        jid = model.addJoint(parent, jmodel, pin.SE3(np.eye(3), point - previous), name)
        model.appendBodyToJoint(jid, pin.Inertia.Zero(), pin.SE3.Identity())
        model.addFrame(pin.Frame(child, jid, jid, pin.SE3.Identity(), pin.FrameType.BODY))
        return jid

    if skeleton.cmc_type == "spherical":
        parent = add(
            0, pin.JointModelSpherical(), skeleton.cmc_centre, np.zeros(3), "cmc", "metacarpal"
        )
        previous = skeleton.cmc_centre
        hinges = skeleton.joints[2:]
    else:
        parent, previous = 0, np.zeros(3)
        hinges = skeleton.joints
    for joint in hinges:
        parent = add(
            parent,
            pin.JointModelRevoluteUnaligned(joint.direction),
            joint.point,
            previous,
            joint.name,
            joint.child,
        )
        previous = joint.point
    if skeleton.cmc_type != "spherical":
        model.lowerPositionLimit = skeleton.lower.copy()
        model.upperPositionLimit = skeleton.upper.copy()
    return model


def axis_rotation(u: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix by ``angle`` [rad] about the unit vector ``u`` (Pinocchio's exp3)."""
    return pin.exp3(np.asarray(u, dtype=float) * float(angle))


def cmc_orientation(skeleton: Skeleton, q: np.ndarray) -> np.ndarray:
    """The metacarpal's orientation given by the two CMC hinge angles (the rotation part of
    the paper's T1); a spherical CMC takes this orientation about its centre."""
    return axis_rotation(skeleton.joints[0].direction, q[0]) @ axis_rotation(
        skeleton.joints[1].direction, q[1]
    )


def pinocchio_q(thumb: ThumbModel, q: np.ndarray) -> np.ndarray:
    """Pinocchio configuration from the five posture angles [rad] (a quaternion x, y, z, w
    for a spherical CMC)."""
    q = np.asarray(q, dtype=float)
    if not thumb.spherical:
        return q
    quat = pin.Quaternion(cmc_orientation(thumb.skeleton, q)).coeffs()
    return np.concatenate([quat, q[2:]])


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
    q = np.asarray(q, dtype=float)
    if q.shape == (len(JOINT_NAMES),):  # one posture, in Python floats (the common call)
        lows, highs = skeleton.limits
        if all(
            math.isfinite(v) and (allow_out_of_range or a - RANGE_SLACK <= v <= b + RANGE_SLACK)
            for v, a, b in zip(q.tolist(), lows, highs, strict=True)
        ):
            return
    q = np.atleast_2d(q)
    if q.shape[-1] != len(JOINT_NAMES):
        raise InvalidValue(f"expected {len(JOINT_NAMES)} joint angles, got {q.shape[-1]}")
    bad = ~np.isfinite(q)
    if bad.any():
        j = int(np.argwhere(bad)[0][1])
        raise InvalidValue(f"joint angle {JOINT_NAMES[j]} is {q[bad][0]} (not a finite number)")
    if allow_out_of_range:
        return
    lo, hi = skeleton.lower, skeleton.upper
    out = (q < lo - RANGE_SLACK) | (q > hi + RANGE_SLACK)
    if out.any():
        row, j = (int(v) for v in np.argwhere(out)[0])
        raise AngleOutOfRange(JOINT_NAMES[j], q[row, j] / DEG, lo[j] / DEG, hi[j] / DEG)


def body_placements(thumb: ThumbModel, q: np.ndarray) -> list[pin.SE3]:
    """Placement of every body frame in the trapezium frame, in ``thumb.bodies`` order, at
    the five posture angles ``q`` [rad]."""
    data = thumb.data  # one Data per model, reused (not shared across threads)
    pin.forwardKinematics(thumb.model, data, pinocchio_q(thumb, q))
    return [data.oMi[k].copy() for k in range(len(thumb.bodies))]


def point_in_world(
    thumb: ThumbModel, placements: list[pin.SE3], body: str, p_ref: np.ndarray
) -> np.ndarray:
    """World position [m] of a point fixed in ``body`` given at the reference posture."""
    k = thumb.body_index(body)
    return placements[k].act(np.asarray(p_ref, dtype=float) - thumb.body_origin(body))


def dof_axes(thumb: ThumbModel, placements: list[pin.SE3]) -> tuple[np.ndarray, np.ndarray]:
    """For each equilibrium DOF: a world point (n, 3) [m] and a unit direction (n, 3) of the
    axis its moment equation is about (a hinge axis, or a trapezium axis through the ball
    centre)."""
    pts, dirs = [], []
    if thumb.spherical:
        for k in range(3):
            pts.append(placements[1].translation)
            dirs.append(np.eye(3)[k])
        hinges = list(zip(thumb.skeleton.joints[2:], range(2, 5), strict=True))
    else:
        hinges = list(zip(thumb.skeleton.joints, range(1, 6), strict=True))
    for joint, jid in hinges:
        pts.append(placements[jid].translation)
        dirs.append(placements[jid].rotation @ joint.direction)
    return np.array(pts), np.array(dirs)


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
