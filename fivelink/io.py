"""Read the TOML data files into frozen spec objects, converting mm/deg/cm^2 to SI once.

Every malformed or incomplete file raises :class:`DataFileError` naming the file and the key.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import DataFileError, UnknownName
from .resources import DEFAULT_MODEL, data_dir
from .spec import (
    BLOCK_KINDS,
    BODY_NAMES,
    CMC_TYPES,
    JOINT_NAMES,
    MP_AXIS_ORDERS,
    MUSCLE_NAMES,
    PCSA_SETS,
    SURFACE_NAMES,
    Block,
    ControlPoint,
    Joint,
    Landmark,
    Load,
    Posture,
    Skeleton,
    Surface,
    Tendon,
)
from .units import CM2, DEG, MM

UNIT_TOL = 1e-4  #: a direction whose norm differs from 1 by more than this is an error


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, reporting syntax errors as :class:`DataFileError`."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise DataFileError(path, "file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(path, f"malformed TOML: {exc}") from None


class _Table:
    """Typed, validated access to one TOML table, errors naming file and key."""

    def __init__(self, path: Path, data: dict[str, Any], prefix: str = "") -> None:
        self.path, self.data, self.prefix = path, data, prefix

    def _key(self, key: str) -> str:
        return f"{self.prefix}{key}"

    def fail(self, key: str, msg: str) -> DataFileError:
        return DataFileError(self.path, f"key '{self._key(key)}': {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def get(self, key: str) -> Any:
        if key not in self.data:
            raise DataFileError(self.path, f"missing key '{self._key(key)}'")
        return self.data[key]

    def table(self, key: str) -> _Table:
        value = self.get(key)
        if not isinstance(value, dict):
            raise self.fail(key, "expected a table")
        return _Table(self.path, value, f"{self._key(key)}.")

    def tables(self, key: str) -> list[_Table]:
        value = self.get(key)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self.fail(key, "expected an array of tables ([[...]])")
        return [_Table(self.path, v, f"{self._key(key)}[{i}].") for i, v in enumerate(value)]

    def str(
        self, key: str, choices: Iterable[str] | None = None, default: str | None = None
    ) -> str:
        if default is not None and key not in self.data:
            return default
        value = self.get(key)
        if not isinstance(value, str) or not value.strip():
            raise self.fail(key, "expected a non-empty string")
        if choices is not None and value not in choices:
            raise self.fail(key, f"'{value}' is not one of {', '.join(choices)}")
        return value

    def str_list(self, key: str) -> tuple[str, ...]:
        value = self.get(key)
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise self.fail(key, "expected a non-empty list of strings")
        return tuple(value)

    def number(self, key: str, positive: bool = False) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value):
            raise self.fail(key, f"expected a finite number, got {value}")
        if positive and value <= 0.0:
            raise self.fail(key, f"must be > 0, got {value:g}")
        return value

    def vector(self, key: str, n: int = 3, unit: bool = False) -> np.ndarray:
        value = self.get(key)
        if (
            not isinstance(value, list)
            or len(value) != n
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        ):
            raise self.fail(key, f"expected a list of {n} numbers, got {value!r}")
        vec = np.array(value, dtype=float)
        if not np.all(np.isfinite(vec)):
            raise self.fail(key, f"expected finite numbers, got {value!r}")
        if unit:
            norm = float(np.linalg.norm(vec))
            if abs(norm - 1.0) > UNIT_TOL:
                raise self.fail(key, f"direction must be a unit vector, its norm is {norm:.6g}")
            vec = vec / norm
        return vec


# --------------------------------------------------------------------------- skeleton


def resolve(kind: str, name_or_path: str | Path, directory: str | Path | None = None) -> Path:
    """Path of a data file given its name (looked up in ``directory`` or the shipped one) or
    its path."""
    candidate = Path(name_or_path)
    if candidate.suffix == ".toml" and candidate.is_file():
        return candidate
    if candidate.is_dir():  # a directory holding exactly one file of this kind
        files = sorted(candidate.glob("*.toml"))
        if len(files) == 1:
            return files[0]
        raise DataFileError(
            candidate,
            f"expected one {kind} file (*.toml) in the directory, found {len(files)}: {', '.join(f.name for f in files) or 'none'}",
        )
    base = Path(directory) if directory is not None else data_dir(kind)
    path = base / f"{name_or_path}.toml"
    if not path.is_file():
        raise UnknownName(kind.rstrip("s"), str(name_or_path), available(kind, directory))
    return path


def available(kind: str, directory: str | Path | None = None) -> list[str]:
    """Names of the data files of a kind in ``directory`` (default: the shipped one)."""
    base = Path(directory) if directory is not None else data_dir(kind)
    if not base.is_dir():
        raise DataFileError(base, f"{kind} directory not found")
    return sorted(p.stem for p in base.glob("*.toml"))


def load_skeleton(
    name_or_path: str | Path = DEFAULT_MODEL,
    directory: str | Path | None = None,
    mp_axis_order: str | None = None,
) -> Skeleton:
    """Load a skeleton file (``models/<name>.toml``).

    Args:
        name_or_path: Model name or path to a ``.toml`` file.
        directory: Directory to look names up in (default: the shipped ``models/``).
        mp_axis_order: Override of the file's ``mp_axis_order`` (``fe_proximal`` or
            ``aa_proximal``).
    """
    path = resolve("models", name_or_path, directory)
    root = _Table(path, read_toml(path))
    if root.has("base"):
        return _load_variant(root, path, directory, mp_axis_order)
    order = mp_axis_order or root.str("mp_axis_order", MP_AXIS_ORDERS)
    if order not in MP_AXIS_ORDERS:
        raise UnknownName("MP axis order", order, MP_AXIS_ORDERS)
    bodies = root.table("bodies")
    for b in BODY_NAMES:
        bodies.str(b)
    joints_t = root.table("joints")
    joints = []
    expected_chain = list(zip(BODY_NAMES[:-1], BODY_NAMES[1:], strict=True))
    for name, (parent, child) in zip(JOINT_NAMES, expected_chain, strict=True):
        jt = joints_t.table(name)
        if jt.str("parent") != parent or jt.str("child") != child:
            raise jt.fail("parent", f"joint {name} must connect {parent} -> {child}")
        key = "point_mm_aa_proximal" if (name == "mp_aa" and order == "aa_proximal") else "point_mm"
        lo, hi = jt.vector("range_deg", 2)
        if not lo < hi:
            raise jt.fail("range_deg", f"lower limit {lo:g} must be below upper limit {hi:g}")
        if not (lo <= 0.0 <= hi):
            raise jt.fail("range_deg", "the range must contain the reference posture (0 deg)")
        joints.append(
            Joint(
                name=name,
                parent=parent,
                child=child,
                point=jt.vector(key) * MM,
                direction=jt.vector("direction", unit=True),
                range=(lo * DEG, hi * DEG),
                source=jt.str("source"),
                range_source=jt.str("range_source"),
            )
        )
    extra = set(joints_t.data) - set(JOINT_NAMES)
    if extra:
        raise joints_t.fail(sorted(extra)[0], f"unknown joint; valid: {', '.join(JOINT_NAMES)}")
    landmarks = {}
    for lname, _ in root.table("landmarks").data.items():
        lt = root.table("landmarks").table(lname)
        landmarks[lname] = Landmark(
            name=lname,
            body=lt.str("body", BODY_NAMES),
            position=lt.vector("position_mm") * MM,
            source=lt.str("source"),
        )
    for required in ("tip", "pulp", "p2_ulnar", "trapezium_distal_surface"):
        if required not in landmarks:
            raise DataFileError(path, f"missing key 'landmarks.{required}'")
    surfaces = {}
    st = root.table("surfaces")
    first_distal = {"cmc": "metacarpal", "mp": "proximal_phalanx", "ip": "distal_phalanx"}
    for sname, proximal in zip(
        SURFACE_NAMES, ("trapezium", "metacarpal", "proximal_phalanx"), strict=True
    ):
        sf = st.table(sname)
        if sf.str("proximal") != proximal:
            raise sf.fail("proximal", f"the {sname} surface belongs to {proximal}")
        centre = sf.str("centre", sorted(landmarks))
        if landmarks[centre].body != proximal:
            raise sf.fail(
                "centre", f"landmark '{centre}' is on {landmarks[centre].body}, not {proximal}"
            )
        surfaces[sname] = Surface(
            name=sname,
            proximal=proximal,
            centre=landmarks[centre].position,
            normal=sf.vector("normal", unit=True),
            first_distal=first_distal[sname],
            source=sf.str("source"),
        )
    radii = {}
    if root.has("display"):
        rt = root.table("display").table("bone_radii_mm")
        rt.str("source")
        for bone in ("trapezium", "metacarpal", "proximal_phalanx", "distal_phalanx"):
            r0, r1 = rt.vector(bone, 2)
            if r0 <= 0 or r1 <= 0:
                raise rt.fail(bone, f"radii must be > 0, got {r0:g}, {r1:g}")
            radii[bone] = (r0 * MM, r1 * MM)
    return Skeleton(
        bone_radii=radii,
        surfaces=surfaces,
        name=root.str("name"),
        joints=tuple(joints),
        landmarks=landmarks,
        mp_axis_order=order,
        description=root.str("description", default=""),
        path=str(path),
    )


#: A spherical CMC centre must lie within this distance [m] of the box around the
#: skeleton's landmarks and axis points.
CENTRE_MARGIN = 30.0 * MM


def _load_variant(root: _Table, path: Path, directory, mp_axis_order) -> Skeleton:
    """A model file that changes a base model: ``base = "<model>"`` plus a ``[cmc]`` table
    (``type = "spherical"``, ``centre_mm``, ``source``)."""
    import dataclasses

    base_name = root.str("base")
    if Path(base_name).stem == path.stem:
        raise root.fail("base", "a model cannot be its own base")
    base = load_skeleton(
        base_name, directory if directory is not None else path.parent, mp_axis_order
    )
    cmc = root.table("cmc")
    kind = cmc.str("type", CMC_TYPES)
    centre = cmc.vector("centre_mm") * MM if kind == "spherical" else None
    if centre is not None:
        pts = np.array(
            [*(lm.position for lm in base.landmarks.values()), *(j.point for j in base.joints)]
        )
        lo, hi = pts.min(axis=0) - CENTRE_MARGIN, pts.max(axis=0) + CENTRE_MARGIN
        if np.any(centre < lo) or np.any(centre > hi):
            raise cmc.fail(
                "centre_mm",
                f"the centre {np.round(centre / MM, 1).tolist()} mm lies outside the bones' region "
                f"{np.round(lo / MM, 1).tolist()} .. {np.round(hi / MM, 1).tolist()} mm",
            )
    surfaces = dict(base.surfaces)
    if centre is not None:
        # an interposition arthroplasty removes the trapezium: the CMC reaction acts at the ball
        surfaces["cmc"] = dataclasses.replace(
            surfaces["cmc"],
            centre=centre,
            source="the ball centre ([cmc] centre_mm): the joint transmits no moment about it",
        )
    return dataclasses.replace(
        base,
        surfaces=surfaces,
        name=root.str("name"),
        description=root.str("description", default=base.description),
        path=str(path),
        cmc_type=kind,
        cmc_centre=centre,
        cmc_source=cmc.str("source"),
    )


# --------------------------------------------------------------------------- tendons


def load_tendon(name_or_path: str | Path, directory: str | Path | None = None) -> Tendon:
    """Load one muscle-tendon unit (``tendons/<NAME>.toml``)."""
    path = resolve("tendons", name_or_path, directory)
    root = _Table(path, read_toml(path))
    name = root.str("name")
    points = []
    seen: set[str] = set()
    for pt in root.tables("points"):
        pname = pt.str("name")
        if pname in seen:
            raise pt.fail("name", f"duplicate control point '{pname}'")
        seen.add(pname)
        points.append(
            ControlPoint(
                name=pname,
                body=pt.str("body", BODY_NAMES),
                position=pt.vector("position_mm") * MM,
                source=pt.str("source"),
            )
        )
    blocks = []
    for bt in root.tables("blocks"):
        kind = bt.str("kind", BLOCK_KINDS)
        pts = bt.str_list("points")
        for p in pts:
            if p not in seen:
                raise bt.fail(
                    "points", f"unknown control point '{p}'; defined: {', '.join(sorted(seen))}"
                )
        joint = bt.str("joint", JOINT_NAMES) if bt.has("joint") else None
        before = bt.str("before", sorted(seen)) if bt.has("before") else None
        after = bt.str("after", sorted(seen)) if bt.has("after") else None
        if kind == "A" and len(pts) < 2:
            raise bt.fail("points", "block A needs at least two points")
        if kind in "BEF" and len(pts) != 2:
            raise bt.fail("points", f"block {kind} spans exactly two points (start, end)")
        if kind in "BE" and joint is None:
            raise DataFileError(
                path, f"missing key '{bt.prefix}joint' (block {kind} crosses a hinge)"
            )
        if kind in "BF" and (before is None or after is None):
            raise DataFileError(
                path,
                f"missing key '{bt.prefix}{'before' if before is None else 'after'}' "
                f"(block {kind} takes its tangents from the neighbouring points)",
            )
        blocks.append(Block(kind=kind, points=pts, joint=joint, before=before, after=after))
    for prev, nxt in zip(blocks[:-1], blocks[1:], strict=True):
        if prev.points[-1] != nxt.points[0]:
            raise DataFileError(
                path,
                f"blocks do not join: one ends at '{prev.points[-1]}', the next starts at "
                f"'{nxt.points[0]}'",
            )
    pattern = root.str("pattern")
    actual = "".join(b.kind for b in blocks)
    if pattern != actual:
        raise DataFileError(
            path, f"key 'pattern': '{pattern}' does not match the blocks ('{actual}')"
        )
    pcsa_t = root.table("pcsa_cm2")
    src_t = root.table("pcsa_source")
    pcsa = {s: pcsa_t.number(s, positive=True) * CM2 for s in PCSA_SETS}
    pcsa_source = {s: src_t.str(s) for s in PCSA_SETS}
    return Tendon(
        name=name,
        pattern=pattern,
        points=tuple(points),
        blocks=tuple(blocks),
        pcsa=pcsa,
        pcsa_source=pcsa_source,
        description=root.str("description", default=""),
        pattern_note=root.str("pattern_note", default=""),
        path=str(path),
    )


def load_tendons(
    directory: str | Path | None = None, names: Iterable[str] | None = None
) -> tuple[Tendon, ...]:
    """Load the tendons of a directory (default: the shipped nine), in file-name order or in
    the order of ``names``."""
    if names is None:
        # The paper's muscles in the paper's order, then any others by name.
        names = sorted(
            available("tendons", directory),
            key=lambda n: (MUSCLE_NAMES.index(n) if n in MUSCLE_NAMES else len(MUSCLE_NAMES), n),
        )
    names = list(names)
    if not names:
        raise DataFileError(directory or data_dir("tendons"), "no tendon files (*.toml)")
    return tuple(load_tendon(n, directory) for n in names)


# --------------------------------------------------------------------------- postures


def load_posture(
    name_or_path: str | Path, directory: str | Path | None = None, skeleton: Skeleton | None = None
) -> Posture:
    """Load a task posture (``postures/<name>.toml``). Landmark names in the load are looked up
    in ``skeleton`` (default: the default model)."""
    path = resolve("postures", name_or_path, directory)
    root = _Table(path, read_toml(path))
    at = root.table("angles_deg")
    angles = {j: at.number(j) * DEG for j in JOINT_NAMES}
    extra = set(at.data) - set(JOINT_NAMES)
    if extra:
        raise at.fail(sorted(extra)[0], f"unknown joint; valid: {', '.join(JOINT_NAMES)}")
    load = None
    if root.has("load"):
        lt = root.table("load")
        body = lt.str("body", BODY_NAMES)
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
            point = lt.vector("point_mm") * MM
        load = Load(
            body=body,
            point=point,
            direction=lt.vector("direction", unit=True),
            source=lt.str("source"),
        )
    return Posture(
        name=root.str("name"),
        angles=angles,
        load=load,
        description=root.str("description", default=""),
        angles_source=root.str("angles_source"),
        path=str(path),
    )
