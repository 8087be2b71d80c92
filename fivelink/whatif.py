"""Clinical what-ifs as pure model edits: tendon transfers added to a tendon set, hinge axes
moved or tilted. The palsy presets and transfer files are read by :mod:`fivelink.io`; the
scenarios that combine these edits live in :mod:`fivelink.study`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from .blocks import BLOCK_KINDS, STRAIGHT
from .exceptions import InvalidValue, UnknownName
from .model import axis_rotation
from .spec import JOINT_NAMES, PCSA_SETS, Block, Skeleton, Tendon
from .units import DEG, MM

if TYPE_CHECKING:  # a plain solve imports this module but makes no transfer
    from .spec_whatif import Transfer

# --------------------------------------------------------------------------- transfers


def transferred_tendon(transfer: Transfer, tendons: Sequence[Tendon]) -> Tendon:
    """The new muscle-tendon unit: donor points, then the recipient's path from ``join_at``."""
    from .io.transfers import recipient_tail

    rec = next(t for t in tendons if t.name == transfer.recipient)
    tail = recipient_tail(rec, transfer.join_at, transfer.path)
    lead = Block(kind=STRAIGHT, points=(*(p.name for p in transfer.points), transfer.join_at))
    blocks = (lead, *tail) if len(lead.points) > 1 else tuple(tail)
    # the two leading blocks as one where their kind merges them (two A: one polyline)
    joined = BLOCK_KINDS[blocks[0].kind].join(blocks[0], blocks[1]) if len(blocks) > 1 else None
    if joined is not None:
        blocks = (joined, *blocks[2:])
    used = {n for b in blocks for n in (*b.points, b.before, b.after) if n}
    points = tuple(transfer.points) + tuple(p for p in rec.points if p.name in used)
    return Tendon(
        name=transfer.donor,
        pattern="".join(b.kind for b in blocks),
        points=points,
        blocks=blocks,
        pcsa=transfer.pcsa,
        pcsa_source={s: transfer.pcsa_source for s in PCSA_SETS},
        description=f"{transfer.name}: {transfer.donor} to {transfer.recipient}",
        pattern_note=f"transfer {transfer.name}",
        path=transfer.path,
    )


def apply_transfers(tendons: Sequence[Tendon], transfers: Sequence[Transfer]) -> tuple[Tendon, ...]:
    """Tendons with each transferred unit added (an existing donor's own unit replaced)."""
    out = list(tendons)
    for tr in transfers:
        new = transferred_tendon(tr, tendons)
        if tr.donor_is_existing:
            out = [t for t in out if t.name != tr.donor]
        out.append(new)
    return tuple(out)


# --------------------------------------------------------------------------- moved axes

#: Largest axis displacement [mm] and tilt [deg] accepted by ``perturb_axis``.
MAX_AXIS_SHIFT_MM = 20.0
MAX_AXIS_TILT_DEG = 45.0

DIRECTIONS = {
    "volar": (1, 0, 0),
    "dorsal": (-1, 0, 0),
    "proximal": (0, 1, 0),
    "distal": (0, -1, 0),
    "radial": (0, 0, 1),
    "ulnar": (0, 0, -1),
}


def parse_axis_spec(text: str) -> tuple[str, dict]:
    """``cmc_aa:offset_mm=2,toward=volar,tilt_deg=5,tilt_about=y`` -> (joint, options)."""
    joint, sep, rest = text.partition(":")
    if joint not in JOINT_NAMES:
        raise UnknownName("joint", joint, JOINT_NAMES)
    if not sep or not rest:
        raise InvalidValue(
            f"--axis {text}: expected JOINT:offset_mm=..,toward=..,tilt_deg=..,tilt_about=x|y|z"
        )
    opts: dict = {}
    valid = {"offset_mm", "toward", "tilt_deg", "tilt_about", "dx_mm", "dy_mm", "dz_mm"}
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        key = key.strip()
        if key not in valid or not eq:
            raise InvalidValue(
                f"--axis {text}: unknown or empty option '{item}'; valid: {', '.join(sorted(valid))}"
            )
        if key in ("toward", "tilt_about"):
            opts[key] = value.strip()
        else:
            try:
                opts[key] = float(value)
            except ValueError:
                raise InvalidValue(f"--axis {text}: {key}='{value}' is not a number") from None
            if not math.isfinite(opts[key]):
                raise InvalidValue(f"--axis {text}: {key}={value} is not finite")
    return joint, opts


def perturb_axis(
    skeleton: Skeleton,
    joint: str,
    *,
    offset_mm: float = 0.0,
    toward: str = "volar",
    tilt_deg: float = 0.0,
    tilt_about: str = "y",
    dx_mm: float = 0.0,
    dy_mm: float = 0.0,
    dz_mm: float = 0.0,
) -> Skeleton:
    """A skeleton with one hinge axis moved and/or tilted (a disease-state study).

    Args:
        skeleton: The model to change.
        joint: The hinge.
        offset_mm: Move the axis point this far [mm] ``toward`` volar, dorsal, proximal,
            distal, radial or ulnar (trapezium frame at the reference posture).
        tilt_deg: Turn the axis direction by this angle [deg] about the trapezium-frame axis
            ``tilt_about`` (x, y or z).
        dx_mm, dy_mm, dz_mm: A further translation of the axis point [mm].
    """
    if toward not in DIRECTIONS:
        raise UnknownName("direction", toward, DIRECTIONS)
    if tilt_about not in ("x", "y", "z"):
        raise UnknownName("tilt axis", tilt_about, ("x", "y", "z"))
    if skeleton.cmc_type == "spherical" and joint in ("cmc_fe", "cmc_aa"):
        raise InvalidValue(
            f"--axis {joint}: model '{skeleton.name}' has a ball-joint CMC, no {joint} hinge axis "
            "to move (move the ball centre in its model file instead)"
        )
    j = skeleton.joint(joint)
    shift = (
        offset_mm * np.array(DIRECTIONS[toward], dtype=float) + np.array([dx_mm, dy_mm, dz_mm])
    ) * MM
    if np.linalg.norm(shift) > MAX_AXIS_SHIFT_MM * MM:
        raise InvalidValue(
            f"--axis {joint}: a shift of {np.linalg.norm(shift) / MM:.3g} mm moves the axis out of "
            f"the joint (limit {MAX_AXIS_SHIFT_MM:g} mm; thumb joint surfaces are 10-20 mm across)"
        )
    if abs(tilt_deg) > MAX_AXIS_TILT_DEG:
        raise InvalidValue(
            f"--axis {joint}: a tilt of {tilt_deg:g} deg exceeds {MAX_AXIS_TILT_DEG:g} deg (beyond "
            "that the hinge is another joint motion, not a perturbed axis)"
        )
    rot = axis_rotation(np.eye(3)["xyz".index(tilt_about)], tilt_deg * DEG)
    moved = dataclasses.replace(j, point=j.point + shift, direction=rot @ j.direction)
    joints = tuple(moved if x.name == joint else x for x in skeleton.joints)
    return dataclasses.replace(skeleton, joints=joints, name=f"{skeleton.name} ({joint} moved)")


__all__ = [
    "DIRECTIONS",
    "apply_transfers",
    "parse_axis_spec",
    "perturb_axis",
    "transferred_tendon",
]
