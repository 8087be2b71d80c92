"""The carpus model's geometry input: bone meshes and one rigid transform per bone per posture,
the form a multi-posture CT study produces (paper 002: bones segmented in a reference scan,
then registered through the other postures' scans).

A geometry is a directory with ``geometry.toml`` and the meshes it names::

    [model]
    name = "..."; units = "mm"; source = "..."        # units: "mm" or "m"
    [directions]                                      # anatomical directions, common frame
    radial = [1, 0, 0]; distal = [0, -1, 0]; palmar = [0, 0, -1]
    [bones.scaphoid]
    mesh = "meshes/scaphoid.stl"                      # closed STL (binary or ASCII), in units
    source = "..."
    ...                                               # radius, lunate, capitate, trapezium, trapezoid
    [postures.neutral]                                # the first posture is the reference
    source = "..."
    [postures.neutral.scaphoid]                       # mesh coordinates -> common frame
    rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    translation_mm = [0, 0, 0]                        # in units (translation_mm or translation_m)
    ...

Every posture gives every bone's transform. The default (``fivelink/data/carpus``) is the
myo-sim six-bone subset at MyoArm's wrist postures (``tools/make_carpus.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import DataFileError
from ..io.toml import Table, read_toml
from ..tissue.mesh import TriMesh, read_stl

DEFAULT_DIR = Path(__file__).resolve().parent.parent / "data" / "carpus"
#: The six bones of paper 002's Fig. 1; the scaphoid is the free one.
BONES = ("radius", "scaphoid", "lunate", "capitate", "trapezium", "trapezoid")
MOVING = "scaphoid"


@dataclass(frozen=True)
class Pose:
    """A rigid placement x = R p + t [m] of a bone's mesh coordinates p in the common frame."""

    rotation: np.ndarray
    translation: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        return points @ self.rotation.T + self.translation


@dataclass(frozen=True, eq=False)
class CarpusGeometry:
    """Bones (mesh coordinates [m], outward faces), postures (name -> bone -> Pose), the
    anatomical directions (name -> unit vector, common frame) and the data's provenance."""

    directory: Path
    meshes: dict[str, TriMesh]
    postures: dict[str, dict[str, Pose]]
    directions: dict[str, np.ndarray]
    sources: dict[str, str]
    name: str
    limitation: str

    @property
    def reference(self) -> str:
        return next(iter(self.postures))

    def placed(self, bone: str, posture: str) -> TriMesh:
        p = self.postures[posture][bone]
        return self.meshes[bone].transformed(p.rotation, p.translation)

    def anatomical(self, components) -> np.ndarray:
        """[radial, distal, palmar] components -> a unit vector in the common frame."""
        r, d, p = (float(c) for c in components)
        v = (
            r * self.directions["radial"]
            + d * self.directions["distal"]
            + p * self.directions["palmar"]
        )
        n = np.linalg.norm(v)
        if n == 0:
            raise ValueError("a direction needs a non-zero component")
        return v / n


def _check_closed(path: Path, mesh: TriMesh) -> None:
    f = mesh.faces
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    open_edges = int((counts == 1).sum())
    if open_edges:
        raise DataFileError(
            path,
            f"the mesh is not closed ({open_edges} edges belong to one face); the "
            "carpus model needs closed bone surfaces (inside/outside for contact and wrapping)",
        )


def _orient(mesh: TriMesh) -> TriMesh:
    tri = mesh.vertices[mesh.faces]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum()
    return mesh if vol > 0 else TriMesh(mesh.vertices, mesh.faces[:, ::-1].copy())


def load_geometry(directory: str | Path | None = None) -> CarpusGeometry:
    """Read a geometry directory (see module docstring); errors name the file and key."""
    d = Path(directory) if directory is not None else DEFAULT_DIR
    path = d / "geometry.toml"
    if not path.is_file():
        raise DataFileError(d, "no geometry.toml (a carpus geometry directory needs one)")
    root = Table(path, read_toml(path))
    model = root.table("model")
    units = model.str("units", ["mm", "m"])
    scale = 1e-3 if units == "mm" else 1.0
    dirs = root.table("directions")
    directions = {k: dirs.vector(k, 3, unit=True) for k in ("radial", "distal", "palmar")}
    bones = root.table("bones")
    missing = [b for b in BONES if not bones.has(b)]
    if missing:
        raise DataFileError(path, f"[bones] lacks {', '.join(missing)}; needed: {', '.join(BONES)}")
    meshes, sources = {}, {}
    for b in BONES:
        t = bones.table(b)
        mpath = d / t.str("mesh")
        if not mpath.is_file():
            raise DataFileError(path, f"bones.{b}.mesh: no file {mpath}")
        try:
            mesh = read_stl(mpath, scale)
        except ValueError as exc:
            raise DataFileError(mpath, str(exc)) from None
        _check_closed(mpath, mesh)
        meshes[b] = _orient(mesh)
        sources[b] = t.str("source") if t.has("source") else ""
    pt = root.table("postures")
    postures: dict[str, dict[str, Pose]] = {}
    names = list(pt.data)
    if not names:
        raise DataFileError(path, "[postures] is empty; give at least the reference posture")
    for name in names:
        p = pt.table(name)
        sources[f"posture {name}"] = p.str("source") if p.has("source") else ""
        poses = {}
        for b in BONES:
            if not p.has(b):
                raise DataFileError(path, f"postures.{name} lacks the bone {b!r}")
            bt = p.table(b)
            rot = np.asarray(bt.get("rotation"), dtype=float)
            if (
                rot.shape != (3, 3)
                or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6)
                or np.linalg.det(rot) < 0
            ):
                raise DataFileError(
                    path,
                    f"postures.{name}.{b}.rotation must be a 3x3 rotation matrix (orthonormal, det +1)",
                )
            u, _, vt = np.linalg.svd(rot)
            rot = u @ vt  # the nearest rotation: the file's digits leave ~1e-10 of skew
            key = "translation_mm" if bt.has("translation_mm") else "translation_m"
            tr = np.asarray(bt.vector(key, 3), dtype=float) * (1e-3 if key.endswith("mm") else 1.0)
            poses[b] = Pose(rot, tr)
        postures[name] = poses
    return CarpusGeometry(
        d,
        meshes,
        postures,
        directions,
        sources,
        model.str("name"),
        model.str("limitation") if model.has("limitation") else "",
    )
