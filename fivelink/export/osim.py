"""The thumb as an OpenSim model (``.osim``, OpenSim 4 XML): its bodies, joints, actuators and
the export's record. The muscles' paths and wraps are written by :mod:`.osim_paths`, the B and
F blocks' fits made by :mod:`.osim_fits`, the muscles' parameters by :mod:`.osim_muscles`; the
setup files of one posture are in :mod:`.osim_setup`.

Written as XML directly: OpenSim is not imported (its wheel cannot share a process with
casadi's); ``tests/opensim`` loads the files in OpenSim itself and compares.

The model:

* Bodies ``trapezium`` (welded to ground), ``cmc_link``, ``metacarpal``, ``mp_link``,
  ``proximal_phalanx``, ``distal_phalanx``. Every body frame coincides with the trapezium frame
  at the reference posture, as in fivelink, so control points keep their coordinates. The
  intermediate links of the two 2-DOF joints are massless (1e-6 kg); the bones carry small
  masses only so that the multibody system is regular: gravity is off, as fivelink ignores
  the thumb's weight.
* Five ``PinJoint`` s, one per hinge, both joint frames at the axis point with z along the axis
  direction (body-fixed X-Y-Z Euler angles), so each axis is reproduced exactly. Coordinates
  ``cmc_fe, cmc_aa, mp_fe, mp_aa, ip_fe`` [rad] with fivelink's signs (a positive angle turns
  the child about the axis direction) and ranges.
* One muscle per muscle, named as in fivelink (``actuators``, :data:`ACTUATOR_MODES`):
  a ``Millard2012EquilibriumMuscle`` with a rigid tendon, its maximal isometric force from the
  capacity set and its architecture cited (:mod:`.osim_muscles`), or a ``PathActuator`` with
  optimal force = the same maximal force. Either way OpenSim's static optimization criterion
  (sum of squared activations, with ideal force generators) is fivelink's sum of squared
  stress divided by a constant.
* Paths (``paths``, :data:`PATH_MODES`). How each block kind is held is its own rule
  (:class:`fivelink.blocks.BlockKind`: ``geometry_path``, ``wrap``, ``lepton``). A muscle made
  of blocks a ``GeometryPath`` holds exactly (A straight segments, W cylinders, S spheres) is
  a ``GeometryPath`` through its control points, each wrapping surface a wrap object on its
  bone applying only to its own segment: a W block's ``WrapCylinder`` (the axis and radius,
  quadrant +x toward the middle of the wrap: fivelink's tendon turns about the axis in the
  right-hand sense, straight when the line clears the cylinder), an S block's
  ``WrapSphere``. A muscle with other blocks (B, E, F) is, by default (``function``), a
  ``FunctionBasedPath`` whose length is an ``ExpressionBasedFunction`` of the coordinates it
  crosses: the sum of its blocks, those with a Lepton form (each kind's ``lepton`` rule: A, E,
  W) in closed form (exact), the others (B, F, S) as polynomials of the hinges they cross
  fitted to fivelink's block lengths and moment arms (:mod:`.lepton`; errors printed and in
  the model's ``credits``); OpenSim applies its tension as joint torques, so its JointReaction
  omits that muscle's compression. ``points``: a ``GeometryPath`` for every muscle, B, E and F
  blocks as straight segments through their control points (compression included, moment arms
  approximate).
* One reserve ``CoordinateActuator`` per coordinate, optimal force :data:`RESERVE_NM` N·m: so
  weak that static optimization leaves them near zero (the cross-check checks this).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..atomic import write_files
from ..blocks import BLOCK_KINDS
from ..exceptions import InvalidValue
from ..paths import PathModel, moment_arms_batch
from ..spec import JOINT_NAMES, PCSA_SETS, Skeleton
from ..version import __version__
from .osim_fits import ARM_TOL_MM, FIT_CACHE_VERSION, N_FIT, N_TEST, ORDERS, block_groups, fit_paths
from .osim_muscles import ACTUATOR_MODES, MuscleParameters, muscle_parameters
from .osim_paths import (
    CYLINDER_MARGIN_RADII,
    PATH_MODES,
    euler_of,
    geometry_path,
    wrap_objects,
    write_function_path,
    write_geometry_path,
    write_wrap,
)
from .polyfit import PolyFit
from .xml import body_path, document, sub, vec

#: The model writer's names and, as before the split, the paths' and the fits' (:mod:`.osim_paths`,
#: :mod:`.osim_fits`).
__all__ = [
    "ARM_TOL_MM",
    "BONE_MASS_KG",
    "CYLINDER_MARGIN_RADII",
    "FIT_CACHE_VERSION",
    "GEOMETRY_DIR",
    "INERTIA_PER_KG",
    "LINK_MASS_KG",
    "MAX_CONTROL",
    "N_FIT",
    "N_RANGE",
    "N_TEST",
    "ORDERS",
    "PATH_MODES",
    "RESERVE_NM",
    "OsimExport",
    "block_groups",
    "check_exportable",
    "export_osim",
    "fit_paths",
    "geometry_path",
    "kind_words",
    "mesh_files",
]

#: The muscles' largest control (activation; see export_osim).
MAX_CONTROL = 10000.0
#: Reserve actuators' optimal force [N·m].
RESERVE_NM = 1e-4
#: Samples of the joint ranges for the muscles' path length ranges (and the 32 corners).
N_RANGE = 4000
LINK_MASS_KG = 1e-6
#: Bone masses [kg] (estimates of the order of the thumb's bones; they do not enter a static
#: analysis without gravity) and a small isotropic inertia [kg m^2].
BONE_MASS_KG = {
    "trapezium": 0.005,
    "metacarpal": 0.015,
    "proximal_phalanx": 0.008,
    "distal_phalanx": 0.004,
}
INERTIA_PER_KG = 1e-4


@dataclass(frozen=True)
class OsimExport:
    """An exported model: its XML text and how each muscle was written."""

    xml: str
    fits: dict[str, dict[int, PolyFit]]  # muscle -> block -> polynomial (B, F blocks)
    path_point_muscles: tuple[str, ...]
    approximate: tuple[str, ...] = ()  # straight segments standing in for B/E/F blocks
    meshes: dict[str, bytes] = field(default_factory=dict)  # relative path -> binary STL
    function_muscles: tuple[str, ...] = ()  # FunctionBasedPaths
    actuators: str = ACTUATOR_MODES[0]
    capacity: str = PCSA_SETS[0]
    muscles: dict[str, MuscleParameters] = field(default_factory=dict)
    f_max_n: dict[str, float] = field(default_factory=dict)
    closed_form: tuple[str, ...] = ()  # the model's block kinds with a Lepton form

    def files(self, path) -> dict[Path, bytes]:
        """The model at ``path`` and its bone meshes beside it (the relative paths the model
        names): file -> bytes, the model first."""
        path = Path(path)
        out = {path: self.xml.encode("utf-8")}
        out.update({path.parent / rel: data for rel, data in self.meshes.items()})
        return out

    def write(self, path) -> list[Path]:
        """Write the model to ``path`` and its bone meshes beside it, as one change (all or
        none, :func:`fivelink.atomic.write_files`); returns the files written."""
        return write_files(self.files(path))

    def arm_error_mm(self, muscle: str) -> float:
        """The largest moment-arm error [mm] of ``muscle``'s fitted blocks on their test
        postures (0 for exact paths; summed over blocks: an upper bound)."""
        return sum(f.arm_max_mm for f in self.fits.get(muscle, {}).values())

    def fit_report(self) -> str:
        exact = [m for m in self.path_point_muscles if m not in self.approximate]
        lines = ["path points (exact): " + ", ".join(exact)]
        if self.approximate:
            lines.append(
                "path points through the control points (straight segments instead of the "
                "blocks; moment arms approximate): " + ", ".join(self.approximate)
            )
        if self.function_muscles:
            lines.append(
                f"function-based paths ({', '.join(self.closed_form)} blocks in closed form): "
                + ", ".join(self.function_muscles)
                + "; OpenSim applies their tension as joint torques, so its JointReaction "
                "omits their joint compression (export with --paths points for reactions)"
            )
        for name, fs in self.fits.items():
            for k, f in fs.items():
                coords = ", ".join(JOINT_NAMES[c] for c in f.coordinates)
                lines.append(
                    f"{name} block {k + 1}: polynomial of order {f.order} in ({coords}); length "
                    f"RMS {f.length_rms_mm:.6f} mm, moment arm worst {f.arm_max_mm:.6f} mm "
                    f"({N_TEST} test postures)"
                )
        if self.actuators == "muscles":
            lengthened = [n for n, m in self.muscles.items() if m.lengthened]
            lines.append(
                "muscles: Millard2012EquilibriumMuscle, rigid tendon, maximal isometric force "
                f"from capacity set '{self.capacity}', fibres optimal at mid-range"
                + (f" (tendon slack lengthened: {', '.join(lengthened)})" if lengthened else "")
            )
        else:
            lines.append(f"muscles: PathActuators, optimal force from capacity set '{self.capacity}'")
        return "\n".join(lines)


def _euler_xyz(z: np.ndarray) -> tuple[float, float, float]:
    """Body-fixed X-Y-Z angles of a frame whose z axis is the unit vector ``z``."""
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - ref.dot(z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return euler_of(np.column_stack([x, y, z]))


def _offset_frame(frames: ET.Element, name: str, body_path: str, point, euler) -> None:
    f = sub(frames, "PhysicalOffsetFrame", name=name)
    sub(f, "socket_parent", body_path)
    sub(f, "translation", vec(point))
    sub(f, "orientation", vec(euler))


def _stl(vertices: np.ndarray, faces: np.ndarray) -> bytes:
    import struct

    tri = vertices[faces].astype(np.float32)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    rec = np.zeros(len(faces), dtype=[("n", "<3f4"), ("v", "<9f4"), ("a", "<u2")])
    rec["n"] = n
    rec["v"] = tri.reshape(-1, 9)
    return (
        b"fivelink bone mesh (myo-sim, Apache-2.0)".ljust(80, b" ")
        + struct.pack("<I", len(faces))
        + rec.tobytes()
    )


#: Where :meth:`OsimExport.write` puts the bone meshes, relative to the model file.
GEOMETRY_DIR = "thumb_geometry"


def check_exportable(skel: Skeleton) -> None:
    """Only five-hinge models are written (OpenSim's ball joint is not fivelink's CMC)."""
    if skel.cmc_type == "spherical":
        raise InvalidValue(
            f"export osim writes five-hinge models; '{skel.name}' has a spherical CMC "
            "(choose a hinge model, e.g. --model hollister-ruhm)"
        )


def mesh_files(skel: Skeleton, geometry_dir: str | None = GEOMETRY_DIR) -> list[str]:
    """The bone meshes :func:`export_osim` attaches for ``skel`` (paths relative to the
    model file), known before the export is built."""
    from ..view.meshes import bone_meshes

    bones = bone_meshes(skel) if geometry_dir else None
    return [f"{geometry_dir}/{n}.stl" for n in bones] if bones else []


def export_osim(
    pm: PathModel,
    *,
    pcsa_set: str = PCSA_SETS[0],
    paths: str = PATH_MODES[0],
    actuators: str = ACTUATOR_MODES[0],
    seed: int = 0,
    geometry_dir: str | None = GEOMETRY_DIR,
) -> OsimExport:
    """The OpenSim model of ``pm`` (five-hinge models only), maximal forces from the capacity
    set ``pcsa_set``, muscles written as ``actuators`` (:data:`ACTUATOR_MODES`), non-straight
    paths as ``paths`` (:data:`PATH_MODES`). With the bone meshes
    (:mod:`fivelink.view.meshes`, when they fit the skeleton) each bone body gets its mesh as
    attached geometry, written by :meth:`OsimExport.write` into ``geometry_dir`` beside the
    model (body frames coincide with the trapezium frame at the reference posture, so the
    meshes keep fivelink's coordinates)."""
    from ..io.capacity import capacity_set, missing_capacity
    from ..units import CM2
    from .lepton import length_expression

    skel = pm.thumb.skeleton
    check_exportable(skel)
    if paths not in PATH_MODES:
        raise InvalidValue(f"unknown path mode '{paths}' (valid: {', '.join(PATH_MODES)})")
    if actuators not in ACTUATOR_MODES:
        raise InvalidValue(
            f"unknown actuator mode '{actuators}' (valid: {', '.join(ACTUATOR_MODES)})"
        )
    cs = capacity_set(pcsa_set)
    missing_capacity(cs.name, pm.tendons)
    f_max = {t.name: t.pcsa[cs.name] / CM2 * cs.specific_tension for t in pm.tendons}
    function = [t for t in pm.tendons if paths == "function" and not geometry_path(t)]
    wraps = wrap_objects(pm, [t for t in pm.tendons if t not in function])
    fits = fit_paths(pm, seed=seed) if function else {}
    closed = _kinds(pm.tendons, lambda v: v.lepton is not None)
    fitted = _kinds(pm.tendons, lambda v: v.lepton is None)
    exprs = {t.name: length_expression(pm.thumb, t, fits.get(t.name, {})) for t in function}
    params: dict[str, MuscleParameters] = {}
    if actuators == "muscles":
        params = muscle_parameters(pm.names, f_max, _length_ranges(pm, seed))
    doc = ET.Element("OpenSimDocument", Version="40600")
    model = sub(doc, "Model", name=f"fivelink_{skel.name}")
    credits = (
        f"Exported by fivelink {__version__} from model '{skel.name}' ({skel.path}) and tendons "
        f"{', '.join(t.name for t in pm.tendons)}. Lengths in m, angles in rad, forces in N. "
        f"Maximal forces: capacity set '{cs.name}' ({cs.specific_tension:g} N/cm^2). "
        + (
            "Function-based paths: fivelink's block lengths as expressions of the coordinates, "
            + ", ".join(
                [f"{kind_words(closed)} blocks in closed form"] * bool(closed)
                + [f"{kind_words(fitted)} blocks as fitted polynomials"] * bool(fitted)
            )
            + " ("
            + "; ".join(
                f"{n} block {k + 1} order {f.order}, moment arm worst {f.arm_max_mm:.6f} mm"
                for n, fs in fits.items()
                for k, f in fs.items()
            )
            + "); OpenSim's JointReaction omits their joint compression (a FunctionBasedPath "
            "applies its tension as joint torques)."
            if function
            else "Paths: a GeometryPath for every muscle (blocks a GeometryPath does not hold "
            "exactly as straight segments through their control points: moment arms "
            "approximate, compression included)."
        )
        + (
            " Muscles: Millard2012EquilibriumMuscle, rigid tendon, architecture from "
            "MoBL-ARMS (Holzbaur 2005) and AnyBody RUHM (see fivelink/export/"
            "muscle_architecture.toml), fibres at optimal length at the middle of each path's "
            "length range."
            if params
            else ""
        )
    )
    sub(model, "credits", credits)
    sub(
        model,
        "publications",
        "Giurintano DJ, Hollister AM, Buford WL, Thompson DE, Myers LM. A virtual five-link "
        "model of the thumb. Med Eng Phys 17:297-303, 1995",
    )
    sub(model, "length_units", "meters")
    sub(model, "force_units", "N")
    sub(model, "gravity", "0 0 0")
    bodyset = sub(model, "BodySet", name="bodyset")
    objs = sub(bodyset, "objects")
    from ..view.meshes import THUMB_BONES, bone_meshes

    bones = bone_meshes(skel) if geometry_dir else None
    mesh_files: dict[str, bytes] = {}
    for name in pm.thumb.bodies:
        mass = BONE_MASS_KG.get(name, LINK_MASS_KG)
        b = sub(objs, "Body", name=name)
        if bones is not None:
            shown = [n for n in bones if (n in THUMB_BONES and n == name)]
            shown += [n for n in bones if n not in THUMB_BONES and name == "trapezium"]
            if shown:
                geom = sub(b, "attached_geometry")
                for n in shown:
                    rel = f"{geometry_dir}/{n}.stl"
                    mesh_files[rel] = _stl(bones[n].vertices, bones[n].faces)
                    m = sub(geom, "Mesh", name=f"{n}_mesh")
                    sub(m, "socket_frame", "..")
                    sub(m, "mesh_file", rel)
        if wraps.get(name):
            wset = sub(b, "WrapObjectSet", name="wrapobjectset")
            wobjs = sub(wset, "objects")
            for w in wraps[name]:
                write_wrap(wobjs, w)
            sub(wset, "groups")
        sub(b, "mass", repr(mass))
        sub(b, "mass_center", "0 0 0")
        i = mass * INERTIA_PER_KG
        sub(b, "inertia", f"{i!r} {i!r} {i!r} 0 0 0")
    sub(bodyset, "groups")
    jointset = sub(model, "JointSet", name="jointset")
    jobjs = sub(jointset, "objects")
    weld = sub(jobjs, "WeldJoint", name="trapezium_weld")
    sub(weld, "socket_parent_frame", "ground_offset")
    sub(weld, "socket_child_frame", "trapezium_offset")
    frames = sub(weld, "frames")
    _offset_frame(frames, "ground_offset", "/ground", np.zeros(3), (0.0, 0.0, 0.0))
    _offset_frame(frames, "trapezium_offset", "/bodyset/trapezium", np.zeros(3), (0.0, 0.0, 0.0))
    for j in skel.joints:
        e = _euler_xyz(j.direction)
        pj = sub(jobjs, "PinJoint", name=f"{j.name}_joint")
        sub(pj, "socket_parent_frame", f"{j.parent}_offset")
        sub(pj, "socket_child_frame", f"{j.child}_offset")
        coords = sub(pj, "coordinates")
        c = sub(coords, "Coordinate", name=j.name)
        sub(c, "default_value", "0")
        sub(c, "range", vec(j.range))
        sub(c, "clamped", "false")
        frames = sub(pj, "frames")
        _offset_frame(frames, f"{j.parent}_offset", body_path(j.parent), j.point, e)
        _offset_frame(frames, f"{j.child}_offset", body_path(j.child), j.point, e)
    sub(jointset, "groups")
    forceset = sub(model, "ForceSet", name="forceset")
    fobjs = sub(forceset, "objects")
    straight = []
    joint_of = {j.name: f"{j.name}_joint" for j in skel.joints}
    for t in pm.tendons:
        mp = params.get(t.name)
        extra = mp.extra_length_m if mp is not None else 0.0
        # controls unbounded above, as fivelink's forces are (its criterion has no force cap:
        # at 10 N of wide grasp APL and EPB pull beyond their maximal force); a forward
        # simulation should set max_control 1
        act = sub(fobjs, "Millard2012EquilibriumMuscle" if mp else "PathActuator", name=t.name)
        sub(act, "min_control", "0")
        sub(act, "max_control", repr(MAX_CONTROL))
        if t.name in exprs:
            write_function_path(act, exprs[t.name], extra, joint_of)
        else:
            straight.append(t.name)
            write_geometry_path(act, t, extra, wraps)
        if mp is not None:
            sub(act, "max_isometric_force", repr(mp.max_isometric_force_n))
            sub(act, "optimal_fiber_length", repr(mp.optimal_fiber_length_m))
            sub(act, "tendon_slack_length", repr(mp.tendon_slack_length_m))
            sub(act, "pennation_angle_at_optimal", repr(mp.pennation_rad))
            sub(act, "ignore_tendon_compliance", "true")
            sub(act, "default_activation", "0.05")
            # activations down to 0 (fivelink's forces do), and the active force-length
            # curve's floor at 0, which the damped fibre model (fiber_damping 0.1) sets itself
            sub(act, "minimum_activation", "0")
            curve = sub(act, "ActiveForceLengthCurve", name="ActiveForceLengthCurve")
            sub(curve, "minimum_value", "0")
        else:
            sub(act, "optimal_force", repr(f_max[t.name]))
    for j in skel.joints:
        ca = sub(fobjs, "CoordinateActuator", name=f"reserve_{j.name}")
        sub(ca, "min_control", "-10000")
        sub(ca, "max_control", "10000")
        sub(ca, "coordinate", j.name)
        sub(ca, "optimal_force", repr(RESERVE_NM))
    sub(forceset, "groups")
    approx = tuple(t.name for t in pm.tendons if t.name in straight and not geometry_path(t))
    return OsimExport(
        document(doc),
        fits,
        tuple(straight),
        approx,
        mesh_files,
        tuple(exprs),
        actuators,
        cs.name,
        params,
        f_max,
        closed,
    )


def _kinds(t_list, having) -> tuple[str, ...]:
    """The block kinds of the tendons ``t_list`` for which ``having(kind)`` holds, in the
    registry's order."""
    used = {b.kind for t in t_list for b in t.blocks}
    return tuple(k for k, v in BLOCK_KINDS.items() if k in used and having(v))


def kind_words(letters: tuple[str, ...]) -> str:
    """Block kinds in words: ``A, E and W``."""
    return " and ".join(filter(None, [", ".join(letters[:-1]), letters[-1]])) if letters else ""


def _length_ranges(pm: PathModel, seed: int = 0) -> dict[str, tuple[float, float]]:
    """Each muscle's path length range over the joint ranges [m]: :data:`N_RANGE` random
    postures and the ranges' 32 corners."""
    skel = pm.thumb.skeleton
    lo, hi = skel.lower, skel.upper
    corners = np.array(
        [[hi[j] if (k >> j) & 1 else lo[j] for j in range(5)] for k in range(32)], dtype=float
    )
    rng = np.random.default_rng(seed)
    lengths, _ = moment_arms_batch(pm, np.vstack([corners, rng.uniform(lo, hi, (N_RANGE, 5))]))
    return {
        n: (float(lengths[:, i].min()), float(lengths[:, i].max())) for i, n in enumerate(pm.names)
    }
