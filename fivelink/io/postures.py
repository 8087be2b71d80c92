"""Posture files (``postures/<name>.toml``): joint angles and the load."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..spec import JOINT_NAMES, LOAD_BODIES, Load, Posture, Skeleton
from ..units import DEG, MM
from .datakeys import POSTURE
from .skeleton import load_skeleton
from .toml import Table, check_keys, read_toml, resolve

#: A load point may lie at most this far [mm] from the joint axis of its bone: the distal
#: phalanx is about 25 mm long, the metacarpal about 45 mm (an object held in the grip adds
#: little).
MAX_LOAD_REACH_MM = 80.0
#: ``direction_from_landmark`` needs its landmark at least this far [mm] from the load point.
MIN_TOWARD_MM = 0.5


def _toward_landmark(lt: Table, body: str, point: np.ndarray, skel: Skeleton) -> np.ndarray:
    """``direction_from_landmark``: the unit vector from the load point toward a landmark of
    the same body (e.g. the bone's axis behind a contact point: the inward surface normal)."""
    key = "direction_from_landmark"
    name = lt.str(key)
    if name not in skel.landmarks:
        raise lt.fail(key, f"unknown landmark '{name}'; valid: {', '.join(sorted(skel.landmarks))}")
    mark = skel.landmarks[name]
    if mark.body != body:
        raise lt.fail(key, f"landmark '{name}' is on {mark.body}, not {body}")
    v = mark.position - point
    dist = float(np.linalg.norm(v))
    if dist < MIN_TOWARD_MM * MM:
        raise lt.fail(
            key,
            f"landmark '{name}' is {dist / MM:.3g} mm from the load point; it must be at least "
            f"{MIN_TOWARD_MM:g} mm away to give a direction",
        )
    return v / dist


def load_posture(
    name_or_path: str | Path, directory: str | Path | None = None, skeleton: Skeleton | None = None
) -> Posture:
    """Load a task posture (``postures/<name>.toml``). Landmark names in the load are looked up
    in ``skeleton`` (default: the default model)."""
    path = resolve("postures", name_or_path, directory)
    raw = read_toml(path)
    check_keys(raw, POSTURE, path)
    root = Table(path, raw)
    at = root.table("angles_deg")
    angles = {j: at.number(j) * DEG for j in JOINT_NAMES}
    extra = set(at.data) - set(JOINT_NAMES)
    if extra:
        raise at.fail(sorted(extra)[0], f"unknown joint; valid: {', '.join(JOINT_NAMES)}")
    load = None
    if root.has("load"):
        lt = root.table("load")
        body = lt.str("body", LOAD_BODIES)
        if lt.has("landmark"):
            skel = skeleton or load_skeleton()
            lname = lt.str("landmark")
            if lname not in skel.landmarks:
                raise lt.fail(
                    "landmark",
                    f"unknown landmark '{lname}'; valid: {', '.join(sorted(skel.landmarks))}",
                )
            mark = skel.landmarks[lname]
            if mark.body != body:
                raise lt.fail("landmark", f"landmark '{lname}' is on {mark.body}, not {body}")
            point = mark.position
        else:
            point = lt.point_mm("point_mm") * MM
            skel = skeleton or load_skeleton()
            if body in ("distal_phalanx", "proximal_phalanx", "metacarpal"):
                origin = next(j.point for j in skel.joints if j.child == body)
                reach = float(np.linalg.norm(point - origin)) / MM
                if reach > MAX_LOAD_REACH_MM:
                    raise lt.fail(
                        "point_mm",
                        f"the load point is {reach:.0f} mm from the {body}'s joint axis; "
                        f"a thumb bone is 25-50 mm long (limit {MAX_LOAD_REACH_MM:g} mm)",
                    )
        plane, angle = None, None
        if lt.has("direction_from_landmark") and not lt.has("direction_angle_deg"):
            raise lt.fail(
                "direction_from_landmark",
                "goes with direction_toward and direction_angle_deg (the direction's plane)",
            )
        if lt.has("direction_angle_deg"):
            if lt.has("direction"):
                raise lt.fail("direction", "give either direction or direction_angle_deg, not both")
            if lt.has("direction_from_landmark"):
                if lt.has("direction_from"):
                    raise lt.fail(
                        "direction_from",
                        "give either direction_from or direction_from_landmark, not both",
                    )
                e1 = _toward_landmark(lt, body, point, skeleton or load_skeleton())
            else:
                e1 = lt.vector("direction_from", unit=True)
            e2 = lt.vector("direction_toward", unit=True)
            e2 = e2 - e2.dot(e1) * e1
            if np.linalg.norm(e2) < 1e-6:
                raise lt.fail("direction_toward", "must not be parallel to direction_from")
            plane = (e1, e2 / np.linalg.norm(e2))
            angle = lt.number("direction_angle_deg") * DEG
            direction = math.cos(angle) * plane[0] + math.sin(angle) * plane[1]
        else:
            direction = lt.vector("direction", unit=True)
        load = Load(
            body=body,
            point=point,
            direction=direction,
            source=lt.str("source"),
            plane=plane,
            angle=angle,
        )
    return Posture(
        name=root.name_of_file(),
        angles=angles,
        load=load,
        description=root.str("description", default=""),
        angles_source=root.str("angles_source"),
        path=str(path),
    )
