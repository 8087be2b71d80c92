"""Build ``fivelink/data/carpus/`` (the carpus model's default geometry) from the myo-sim wheel.

    python tools/make_carpus.py PATH/TO/myo_sim   # the unpacked package directory

Needs scikit-image (marching cubes) besides fivelink's own dependencies.

Source: MyoHub myo_sim 0.2.4 (PyPI ``myo-sim``, Apache-2.0), ``models/meshes/{radius, scaphoid,
lunate, capitate, trapezium, trapezoid}.stl`` placed by ``models/arm/assets/myoarm_r_chain.xml``
(body offsets, no rotations, metres). The common frame is MyoArm's radius body frame (x radial,
y proximal, z dorsal for the right arm with the forearm in neutral rotation: the scaphoid lies
+x of the lunate, the pisiform -z of the triquetrum), written in mm.

* The five carpal meshes are MyoArm's as they are (closed, consistently oriented, 2,800-4,700
  faces each), moved to the radius frame.
* MyoArm's radius is a 390-face mesh of the whole bone with holes (55 open edges) and 15
  non-manifold edges in its distal articular surface, too coarse for contact (about 65 vertices
  on its distal 25 mm). The distal 40 mm are rebuilt: fivelink's signed distance to the source
  triangles (``fivelink.tissue.sdf``: the sign of the nearest face's normal, so holes close
  across their rim) on a 0.5 mm grid, a Gaussian of sigma 0.5 mm over the facets, marching
  cubes (scikit-image) on 1 mm cells, closed at the proximal cut. Measured: the rebuilt
  surface lies 0.86 mm (mean; 95th percentile 1.8 mm) from the source triangles; the
  scaphoid and lunate sit 1.8 and 1.6 mm from it at the neutral posture (3.4 and 3.1 mm
  from the source triangles, whose articular hole and folds the rebuild closes). (The
  generalized winding number, tried first, bulged 5.5 mm across the articular hole.)
* Postures (``geometry.toml``): MyoArm's wrist is two hinges at the lunate body's origin,
  ``deviation_r`` about z then ``flexion_r`` about x (MuJoCo applies a body's joints in order),
  and every carpal bone is a child of the lunate body without joints of its own: the six bones'
  carpal five move as one block. + flexion_r turns the distal carpus palmarly (-z): flexion;
  + deviation_r turns it toward +x, the radial side: radial deviation. The paper's postures:
  40 deg flexion and extension, 30 deg ulnar and 10 deg radial deviation, three combinations
  (the paper names 40 deg flexion with 30 deg ulnar deviation; the other two are estimates:
  extension with radial deviation, the dart-thrower's plane, and extension with ulnar
  deviation), and the neutral reference. 30 deg ulnar deviation lies outside MyoArm's range
  (deviation_r >= -10 deg); it is used as a rigid transform.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "fivelink" / "data" / "carpus"
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from make_meshes import world_positions  # noqa: E402

from fivelink.tissue.mesh import TriMesh, read_stl, write_stl  # noqa: E402

BONES = {
    "radius": "radius_r",
    "scaphoid": "scaphoid_r",
    "lunate": "lunate_r",
    "capitate": "capitate_r",
    "trapezium": "trapezium_r",
    "trapezoid": "trapezoid_r",
}
#: posture name -> (flexion_r, deviation_r) [deg]; + flexion, + radial deviation
POSTURES = {
    "neutral": (0.0, 0.0, "the reference posture"),
    "flexion": (40.0, 0.0, "paper: 40 deg of flexion"),
    "extension": (-40.0, 0.0, "paper: 40 deg of extension"),
    "ulnar": (0.0, -30.0, "paper: 30 deg of ulnar deviation (outside MyoArm's -10 deg limit)"),
    "radial": (0.0, 10.0, "paper: 10 deg of radial deviation"),
    "flexion-ulnar": (40.0, -30.0, "paper: 40 deg of flexion with 30 deg of ulnar deviation"),
    "extension-radial": (
        -40.0,
        10.0,
        "estimate: the paper's remaining combinations are not named; extension with radial "
        "deviation (the dart-thrower's plane)",
    ),
    "extension-ulnar": (
        -40.0,
        -30.0,
        "estimate: the paper's remaining combinations are not named; extension with ulnar "
        "deviation",
    ),
}
RADIUS_KEEP_MM = 40.0
GRID_MM = 0.5
SIGMA_MM = 0.5


def rebuild_radius(mesh: TriMesh) -> TriMesh:
    """The distal ``RADIUS_KEEP_MM`` of the radius as a closed, smooth surface (docstring)."""
    from scipy.ndimage import gaussian_filter
    from skimage.measure import marching_cubes

    from fivelink.tissue.sdf import signed_distance

    v = mesh.vertices * 1e-3  # m, as fivelink.tissue works
    y_cut = v[:, 1].min() + RADIUS_KEEP_MM * 1e-3
    keep = (v[mesh.faces][:, :, 1] < y_cut + 0.010).any(axis=1)
    sd = signed_distance(TriMesh(v, mesh.faces[keep]), spacing=GRID_MM * 1e-3, margin=3e-3)
    values = gaussian_filter(sd.values, SIGMA_MM / GRID_MM)
    axes = [sd.origin[k] + sd.spacing * np.arange(sd.counts[k]) for k in range(3)]
    y = np.meshgrid(*axes, indexing="ij")[1]
    values = np.maximum(values, y - y_cut)  # the proximal cut closes it
    verts, faces, _, _ = marching_cubes(values, 0.0, spacing=(sd.spacing,) * 3, step_size=2)
    out = TriMesh((verts + sd.origin) * 1e3, faces.astype(np.int64))
    tri = out.vertices[out.faces]
    vol = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() / 6.0
    if vol < 0:
        out = TriMesh(out.vertices, out.faces[:, ::-1].copy())
    return out


def rot_x(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def rot_z(deg: float) -> np.ndarray:
    a = np.radians(deg)
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


def fmt(x: float) -> str:
    s = f"{x:.9f}".rstrip("0").rstrip(".")
    return "0.0" if s in ("-0", "0") else (s if "." in s else s + ".0")


def main(myo: Path) -> None:
    pos, _ = world_positions(myo / "models" / "arm" / "assets" / "myoarm_r_chain.xml")
    (OUT / "meshes").mkdir(parents=True, exist_ok=True)
    origin = pos["radius_r"]
    faces = {}
    for bone, body in BONES.items():
        m = read_stl(myo / "models" / "meshes" / f"{bone}.stl")
        m = TriMesh((m.vertices + pos[body] - origin) * 1e3, m.faces)
        if bone == "radius":
            m = rebuild_radius(m)
        faces[bone] = len(m.faces)
        write_stl(
            OUT / "meshes" / f"{bone}.stl",
            m,
            header=f"fivelink carpus {bone} [mm], radius frame; from myo_sim 0.2.4",
        )
    centre = (pos["lunate_r"] - origin) * 1e3
    lines = [
        "# The carpus model's default geometry: six bones of paper 002's Fig. 1 as meshes in one",
        "# common frame at the reference posture, and one rigid transform per bone per posture",
        "# (mesh coordinates -> common frame). Written by tools/make_carpus.py; the format is",
        "# documented in fivelink/carpus/geometry.py. A user's CT-derived bones drop in as the",
        "# same files: STL meshes and this table.",
        "",
        "[model]",
        'name = "myo-sim six-bone carpus"',
        'units = "mm"',
        'frame = "MyoArm radius body frame (right arm, forearm in neutral rotation)"',
        'source = "MyoHub myo_sim 0.2.4 (PyPI myo-sim, Apache-2.0): models/meshes/*.stl placed by '
        "models/arm/assets/myoarm_r_chain.xml; the radius's distal 40 mm rebuilt as a closed "
        'smooth surface (tools/make_carpus.py docstring)"',
        'limitation = "MyoArm moves the five carpal bones as one block with the lunate (two '
        "wrist hinges, no intercarpal motion), unlike the CT kinematics of paper 002: the "
        'scaphoid moves only relative to the radius across postures"',
        "",
        "[directions]",
        "# anatomical directions in the common frame (unit vectors)",
        "radial = [1.0, 0.0, 0.0]",
        "distal = [0.0, -1.0, 0.0]",
        "palmar = [0.0, 0.0, -1.0]",
        'source = "MyoArm: the scaphoid lies +x of the lunate (radial), the lunate -y of the '
        'radius (distal), the pisiform -z of the triquetrum (palmar)"',
        "",
    ]
    for bone in BONES:
        lines += [
            f"[bones.{bone}]",
            f'mesh = "meshes/{bone}.stl"',
            f'source = "myo_sim 0.2.4 models/meshes/{bone}.stl at MyoArm body {BONES[bone]}'
            + (", distal 40 mm rebuilt" if bone == "radius" else "")
            + f' ({faces[bone]} faces)"',
            "",
        ]
    for name, (flex, dev, src) in POSTURES.items():
        r = rot_z(dev) @ rot_x(flex)
        t = centre - r @ centre
        lines += [
            f"[postures.{name}]",
            f"flexion_deg = {fmt(flex)}",
            f"deviation_deg = {fmt(dev)}",
            f'source = "{src}; MyoArm flexion_r = {fmt(flex)} deg, deviation_r = {fmt(dev)} deg"',
        ]
        for bone in BONES:
            if bone == "radius":
                rr, tt = np.eye(3), np.zeros(3)
            else:
                rr, tt = r, t
            rows = ", ".join("[" + ", ".join(fmt(x) for x in row) + "]" for row in rr)
            lines += [
                f"[postures.{name}.{bone}]",
                f"rotation = [{rows}]",
                f"translation_mm = [{', '.join(fmt(x) for x in tt)}]",
            ]
        lines.append("")
    (OUT / "geometry.toml").write_text("\n".join(lines))
    lic = myo.parent / "myo_sim-0.2.4.dist-info" / "licenses" / "LICENSE"
    if lic.exists():
        (OUT / "meshes" / "LICENSE-myo_sim").write_text(lic.read_text())
    print(faces)


if __name__ == "__main__":
    main(Path(sys.argv[1]))
