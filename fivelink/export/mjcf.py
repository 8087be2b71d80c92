r"""The thumb as a MuJoCo model (MJCF XML, one self-contained file).

Written as XML directly: MuJoCo is not needed to export; ``tests/test_mujoco.py`` loads the
file in MuJoCo (the ``mujoco`` wheel shares a process with casadi and pinocchio) and compares.

The model:

* Bodies ``trapezium`` (fixed to the world), ``cmc_link``, ``metacarpal``, ``mp_link``,
  ``proximal_phalanx``, ``distal_phalanx``, nested in chain order. Every body frame is the
  trapezium frame at the reference posture, as in fivelink and the OpenSim export, so control
  points, axes and meshes keep their coordinates [m]. Masses and inertias are those of the
  OpenSim export (:mod:`.osim`: small, static analyses do not use them); gravity and contacts
  are off, as fivelink ignores the thumb's weight and the bones do not touch.
* Five ``hinge`` joints named ``cmc_fe ... ip_fe``, each at its axis point with fivelink's axis
  direction (``pos`` and ``axis``: exactly the skeleton's) and range [rad]; a positive angle
  turns the child about the direction, fivelink's sign.
* The bone meshes of the 3D view (:mod:`fivelink.view.meshes`: myo-sim's, Apache-2.0) inline
  as ``mesh`` assets (vertex and face lists), visual only.
* One spatial tendon per muscle, named as in fivelink, through one site per control point
  (``<muscle>_<point>``), and one MuJoCo ``muscle`` actuator on it with the capacity set's
  maximal force (PCSA x specific tension, as ``fivelink muscles`` lists it), MuJoCo's default
  force-length-velocity curves, ``lengthrange`` the tendon's length range over the joint
  ranges (:data:`N_RANGE` samples and the range's corners) and the operating range
  :data:`MUSCLE_RANGE` (no passive force inside the joint ranges).

How fivelink's blocks become MuJoCo path elements (each kind's own rule,
:attr:`fivelink.blocks.BlockKind.mujoco`, written through :class:`_Spatial`; measured by
``tests/test_mujoco.py`` and ``benchmarks/bench_mujoco.py``):

* **A** (straight): sites. Exact.
* **W** (cylinder held on one side): a ``cylinder`` geom on the axis points' body, along the
  axis, with a ``sidesite`` on the wrapped side (the bisector of the wrap at the reference
  posture, three radii from the axis). Exact: MuJoCo's cylinder wrap is fivelink's, tangent
  lines and the helical geodesic, straight when the line clears the cylinder on that side.
* **S** (sphere, free obstacle): a ``sphere`` geom at the centre point, no side site. Exact.
* **E** (arc of 1.0265 x its chord): its chord as a branch of its own behind a ``pulley`` of
  divisor 1 / :data:`~fivelink.blocks.E_LENGTH_RATIO`: MuJoCo sums branch length / divisor,
  so the tendon's length and moment arms are fivelink's exactly. (A tendon made of E blocks
  only has no divisor-1 branch to start with and is refused.)
* **B** (Landsmeer III) and **F** (quartic arc), and any kind without a MuJoCo form: no rigid
  MuJoCo element follows an arc whose shape changes with the joint angle. Each is a weighted sum of straight strands from its
  start bone to its end bone (:mod:`.strands`: fitted to fivelink's moment arms over the
  crossed hinges' ranges, cached), each strand a branch behind a pulley of divisor
  1 / its weight: approximate, to the fit's error (the report, the model's comment and
  :attr:`MjcfExport.fits` carry it; about 0.05 mm for FPL's B, 0.01 mm for EPL's F and
  0.04 mm for EPB's F on 1,000 test postures with the 0.5 tendons; ``make bench-mujoco``
  prints the current figures). :func:`exported_moment_arms` gives the exported paths' moment
  arms without MuJoCo.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..blocks import BLOCK_KINDS, Cylinder, Sphere
from ..exceptions import InvalidValue
from ..paths import PathModel
from ..spec import PCSA_SETS, Tendon
from ..units import CM2
from ..version import __version__
from .osim import BONE_MASS_KG, INERTIA_PER_KG, LINK_MASS_KG, kind_words
from .strands import ARM_TOL_MM, N_TEST, StrandFit, fit_block
from .xml import sub, vec

#: Samples of the joint ranges for the muscles' length ranges (and the 32 corners).
N_RANGE = 4000
#: The muscles' operating range in MuJoCo's normalised length (the ``range`` attribute): the
#: shortest tendon length over the joint ranges at MuJoCo's default 0.75, the longest at the
#: optimal length 1, so that MuJoCo's passive force (which starts beyond 1) is zero inside the
#: joint ranges: fivelink's muscles have no passive force, and every force fivelink finds is
#: then an activation of MuJoCo's muscle (act = force / (F_max FL(L)) at rest).
MUSCLE_RANGE = (0.75, 1.0)
#: The W side site's distance from the cylinder axis, in radii.
SIDE_SITE_RADII = 3.0
BONE_RGBA = "0.89 0.85 0.79 1"
WRAP_RGBA = "0.45 0.55 0.85 0.35"


@dataclass(frozen=True)
class MjcfExport:
    """An exported model: its XML text, which muscles MuJoCo holds exactly and the muscles'
    maximal forces [N] and length ranges [m]."""

    xml: str
    exact: tuple[str, ...]
    approximate: tuple[str, ...]  # muscles with B or F blocks (straight segments)
    capacity: str
    f_max_n: dict[str, float] = field(default_factory=dict)
    length_range_m: dict[str, tuple[float, float]] = field(default_factory=dict)
    fits: dict[str, dict[int, StrandFit]] = field(default_factory=dict)  # muscle -> block -> fit

    def write(self, path) -> Path:
        """Write the model to ``path`` atomically (a temporary file beside it, renamed)."""
        path = Path(path)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(self.xml)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file (mkstemp makes it 0600)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return path

    def arm_error_mm(self, muscle: str) -> float:
        """The fit's largest moment-arm error of ``muscle`` [mm] (0 for exact paths)."""
        return max((f.arm_max_mm for f in self.fits.get(muscle, {}).values()), default=0.0)

    def report(self) -> str:
        held = ", ".join(sorted(k for k, v in BLOCK_KINDS.items() if v.mujoco is not None))
        lines = [f"exact paths ({held} blocks): " + ", ".join(self.exact)]
        for m, fits in self.fits.items():
            for k, f in fits.items():
                lines.append(
                    f"{m}: block {k} as {int((f.weights > 0).sum())} weighted strands, moment "
                    f"arm worst {f.arm_max_mm:.4f} mm, length worst {f.length_max_mm:.4f} mm "
                    f"({N_TEST} test postures)"
                    + (
                        f"; above the {ARM_TOL_MM:g} mm target: the fit did not reach it"
                        if f.arm_max_mm > ARM_TOL_MM
                        else ""
                    )
                )
        lines.append(
            f"muscles: MuJoCo muscle actuators, maximal force from capacity set '{self.capacity}'"
        )
        return "\n".join(lines)


def _range_samples(pm: PathModel, seed: int = 0) -> np.ndarray:
    skel = pm.thumb.skeleton
    lo, hi = skel.lower, skel.upper
    corners = np.array(
        [[hi[j] if (k >> j) & 1 else lo[j] for j in range(5)] for k in range(32)], dtype=float
    )
    rng = np.random.default_rng(seed)
    return np.vstack([corners, rng.uniform(lo, hi, size=(N_RANGE, 5))])


def _site(t: Tendon, point: str) -> str:
    return f"{t.name}_{point}"


#: A branch of a spatial tendon: its divisor, its items, whether the next may continue it.
_Branch = tuple[float, list[tuple[str, ...]], bool]


class _Spatial:
    """The branches of one spatial tendon being written (:class:`fivelink.blocks.MujocoPath`):
    each block kind adds its items (sites, wrapping geoms made in their bodies) to them."""

    def __init__(self, t: Tendon, bodies: dict[str, ET.Element]):
        self.t, self.bodies, self.k = t, bodies, 0  # k: the block being written
        self.branches: list[_Branch] = []

    def site(self, point: str) -> tuple[str, ...]:
        """The site of the tendon's control point ``point``."""
        return ("site", point)

    def branch(self, items, divisor: float = 1.0, joinable: bool = True) -> None:
        """Path items in order, continuing the previous branch of the same divisor."""
        branches = self.branches
        if joinable and branches and branches[-1][2] and branches[-1][0] == divisor:
            prev = branches[-1][1]
            prev.extend(items[1:] if prev[-1] == items[0] else items)
        else:
            branches.append((divisor, list(items), joinable))

    def cylinder(self, c: Cylinder) -> tuple[str, ...]:
        """A cylinder geom along the axis between the axis points, with a side site on the
        wrapped side :data:`SIDE_SITE_RADII` radii from the axis."""
        name = f"{self.t.name}_wrap{self.k}"
        body = self.bodies[c.body]
        sub(
            body,
            "geom",
            name=name,
            type="cylinder",
            size=vec((c.radius, c.half_length)),
            pos=vec(c.centre),
            zaxis=vec(c.axis),
            rgba=WRAP_RGBA,
        )
        sub(
            body,
            "site",
            name=f"{name}_side",
            pos=vec(c.centre + SIDE_SITE_RADII * c.radius * c.side),
        )
        return ("geom", name, f"{name}_side")

    def sphere(self, s: Sphere) -> tuple[str, ...]:
        """A sphere geom (no side site: a free obstacle)."""
        name = f"{self.t.name}_wrap{self.k}"
        sub(
            self.bodies[s.body],
            "geom",
            name=name,
            type="sphere",
            size=repr(s.radius),
            pos=vec(s.centre),
            rgba=WRAP_RGBA,
        )
        return ("geom", name, "")

    def strands(self, fit: StrandFit) -> None:
        """Block ``k``'s weighted strands, each a branch behind a pulley of divisor 1 / its
        weight, their sites in the fit's start and end bodies."""
        t, k = self.t, self.k
        for j, (a, e, w) in enumerate(zip(fit.starts, fit.ends, fit.weights, strict=True)):
            if w <= 0.0:
                continue
            names = (f"{t.name}_block{k}_strand{j}_start", f"{t.name}_block{k}_strand{j}_end")
            sub(self.bodies[fit.start_body], "site", name=names[0], pos=vec(a), group="4")
            sub(self.bodies[fit.end_body], "site", name=names[1], pos=vec(e), group="4")
            self.branch([("named", names[0]), ("named", names[1])], 1.0 / float(w), joinable=False)
        self.branches.append((1.0, [], False))  # the path resumes at the block's end point


def _spatial(
    parent: ET.Element,
    t: Tendon,
    bodies: dict[str, ET.Element],
    fits: dict[int, StrandFit],
) -> None:
    """The spatial tendon of ``t``: branches of divisor 1 first (sites and wrapping geoms),
    then the branches behind pulleys (an E block's chord behind a pulley of divisor
    1 / E_LENGTH_RATIO, each strand of a fitted block behind a pulley of divisor
    1 / its weight)."""
    out = _Spatial(t, bodies)
    for k, b in enumerate(t.blocks):
        out.k = k
        form = BLOCK_KINDS[b.kind].mujoco
        if form is None:
            out.strands(fits[k])
        else:
            form(t, b, out)
    branches = [br for br in out.branches if br[1]]
    if all(div != 1.0 for div, _, _ in branches):
        raise InvalidValue(
            f"export mjcf: tendon '{t.name}' has no straight or wrapped part; MuJoCo's first "
            "tendon branch has divisor 1, so its E and B/F lengths cannot be written"
        )
    branches.sort(key=lambda br: br[0] != 1.0)  # stable: divisor-1 branches first
    sp = sub(parent, "spatial", name=t.name, width="0.0008", rgba="0.75 0.2 0.15 1")
    for n, (div, items, _) in enumerate(branches):
        if n:
            sub(sp, "pulley", divisor=repr(div))
        for it in items:
            if it[0] == "site":
                sub(sp, "site", site=_site(t, it[1]))
            elif it[0] == "named":
                sub(sp, "site", site=it[1])
            else:
                sub(sp, "geom", geom=it[1], **({"sidesite": it[2]} if it[2] else {}))


def export_mjcf(pm: PathModel, *, capacity: str = PCSA_SETS[0], seed: int = 0) -> MjcfExport:
    """The MuJoCo model of ``pm`` (five-hinge models only), muscles' maximal forces from the
    capacity set ``capacity`` (see the module doc)."""
    from ..io.capacity import capacity_set, missing_capacity
    from ..paths import moment_arms_batch
    from ..view.meshes import THUMB_BONES, bone_meshes

    skel = pm.thumb.skeleton
    if pm.thumb.spherical:
        raise InvalidValue(
            f"export mjcf writes five-hinge models; '{skel.name}' has a spherical CMC "
            "(choose a hinge model, e.g. --model hollister-ruhm)"
        )
    cs = capacity_set(capacity)
    by_name = {t.name: t for t in pm.tendons}
    missing_capacity(cs.name, pm.tendons)
    fits = {
        t.name: {
            k: fit_block(pm.thumb, t, k)
            for k, b in enumerate(t.blocks)
            if BLOCK_KINDS[b.kind].mujoco is None
        }
        for t in pm.tendons
    }
    fits = {m: f for m, f in fits.items() if f}
    lengths, _ = moment_arms_batch(pm, _range_samples(pm, seed))
    f_max = {t.name: t.pcsa[cs.name] / CM2 * cs.specific_tension for t in pm.tendons}
    ranges = {}
    for i, t in enumerate(pm.tendons):
        # fivelink's lengths, widened by the strands' largest length error
        err = sum(f.length_max_mm for f in fits.get(t.name, {}).values()) * 1e-3
        ranges[t.name] = (float(lengths[:, i].min()) - err, float(lengths[:, i].max()) + err)

    root = ET.Element("mujoco", model=f"fivelink_{skel.name}")
    root.append(
        ET.Comment(
            f" Exported by fivelink {__version__} from model '{skel.name}' and tendons "
            f"{', '.join(by_name)}. Lengths in m, angles in rad, forces in N. Paths exact "
            f"except {kind_words(tuple(k for k, v in BLOCK_KINDS.items() if v.mujoco is None))} "
            "blocks (weighted strands fitted to fivelink's moment arms: "
            + "; ".join(
                f"{m} block {k} worst {f.arm_max_mm:.4f} mm"
                for m, fs in fits.items()
                for k, f in fs.items()
            )
            + "): see fivelink/export/mjcf.py. Muscle "
            f"maximal forces: capacity set '{cs.name}' ({cs.specific_tension:g} N/cm^2). "
            "Bone meshes: myo-sim (MyoHub), Apache-2.0. "
        )
    )
    comp = sub(root, "compiler", angle="radian", autolimits="true", inertiafromgeom="false")
    sub(comp, "lengthrange", mode="none")  # given per muscle below
    opt = sub(root, "option", gravity="0 0 0")
    sub(opt, "flag", contact="disable")
    default = sub(root, "default")
    sub(default, "geom", contype="0", conaffinity="0", group="1")
    sub(default, "site", size="0.0006", group="3")
    bones = bone_meshes(skel)
    shown: dict[str, list[str]] = {b: [] for b in pm.thumb.bodies}
    if bones is not None:
        asset = sub(root, "asset")
        for n, mesh in bones.items():
            sub(
                asset,
                "mesh",
                name=n,
                vertex=" ".join(f"{x:.7g}" for x in mesh.vertices.ravel()),
                face=" ".join(str(int(i)) for i in mesh.faces.ravel()),
            )
            shown[n if n in THUMB_BONES else "trapezium"].append(n)
    parent = sub(root, "worldbody")
    bodies: dict[str, ET.Element] = {}
    joint_of = {j.child: j for j in skel.joints}
    for name in pm.thumb.bodies:
        b = sub(parent, "body", name=name)
        mass = BONE_MASS_KG.get(name, LINK_MASS_KG)
        inertia = mass * INERTIA_PER_KG
        sub(b, "inertial", pos="0 0 0", mass=repr(mass), diaginertia=vec([inertia] * 3))
        j = joint_of.get(name)
        if j is not None:
            sub(
                b,
                "joint",
                name=j.name,
                type="hinge",
                pos=vec(j.point),
                axis=vec(j.direction),
                range=vec(j.range),
            )
        for n in shown[name]:
            sub(b, "geom", name=f"{n}_mesh", type="mesh", mesh=n, rgba=BONE_RGBA)
        bodies[name] = b
        parent = b
    for t in pm.tendons:
        for p in t.points:
            sub(bodies[p.body], "site", name=_site(t, p.name), pos=vec(p.position))
    tendon = sub(root, "tendon")
    for t in pm.tendons:
        _spatial(tendon, t, bodies, fits.get(t.name, {}))
    act = sub(root, "actuator")
    for t in pm.tendons:
        sub(
            act,
            "muscle",
            name=t.name,
            tendon=t.name,
            force=repr(f_max[t.name]),
            lengthrange=vec(ranges[t.name]),
            range=vec(MUSCLE_RANGE),
        )
    ET.indent(root, space="  ")
    exact = tuple(
        t.name for t in pm.tendons if all(BLOCK_KINDS[b.kind].mujoco is not None for b in t.blocks)
    )
    approx = tuple(n for n in by_name if n not in exact)
    return MjcfExport(
        ET.tostring(root, encoding="unicode") + "\n", exact, approx, cs.name, f_max, ranges, fits
    )


def exported_moment_arms(pm: PathModel, exp: MjcfExport, qs: np.ndarray) -> np.ndarray:
    """The exported paths' moment arms (N, m, 5) [m] at postures ``qs`` (N, 5) [rad], as MuJoCo
    should compute them: fivelink's, with each fitted block's own moment arms replaced by
    its strands'."""
    from ..paths import compile_paths, moment_arms_batch
    from .strands import StrandPoses, single_block

    _, arms = moment_arms_batch(pm, qs)
    arms = arms.copy()
    for i, t in enumerate(pm.tendons):
        for k, fit in exp.fits.get(t.name, {}).items():
            _, block = moment_arms_batch(compile_paths(pm.thumb, [single_block(t, k)]), qs)
            jb, je = pm.thumb.body_index(fit.start_body), pm.thumb.body_index(fit.end_body)
            dofs = tuple(range(jb, je))
            _, strand = StrandPoses(pm.thumb, qs, fit.start_body, fit.end_body, dofs).evaluate(
                fit.starts, fit.ends
            )
            arms[:, i] -= block[:, 0]
            arms[:, i, list(dofs)] += strand @ fit.weights
    return arms
