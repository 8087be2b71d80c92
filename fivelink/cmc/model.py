"""The CMC1 model's data and forces: bones, cartilage, ligaments, muscles (see
``fivelink/data/cmc.toml`` for every number and its source).

Frames: everything in fivelink's trapezium frame [m] (+x volar, +y proximal, +z radial). The
first metacarpal (with the phalanges, rigid) is a free body whose frame has its origin at its
centre of mass (the solid's centroid for a closed mesh, else the vertex centroid) and its axes along the trapezium frame's at the
reference position (the paper: principal axes along the MC1 frame, y its long axis).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, cached_property
from pathlib import Path

import numpy as np

from ..exceptions import DataFileError
from ..io.datakeys import CMC_DATA
from ..io.toml import Table, check_keys, read_toml
from ..spec import TENDON_PCSA_SETS
from ..tissue import ContactSurface, TriMesh, articular_patch, dilate, log_law
from ..tissue.contact import ActiveSurface, FoundationLaw, contact_wrench
from ..tissue.mesh import mass_properties, near_vertices, open_edges
from ..units import MM
from . import muscle as hill
from .geometry import CmcGeometry, default_geometry, load_cmc_geometry
from .saddle import QuadricSurface, Saddle, SaddleSpec, build_saddle
from .whatif import (
    MAX_PRESTRAIN,
    MUSCLE_ANCHORS,
    MUSCLE_FLOORS,
    MUSCLE_STRAINS,
    SURFACES,
    check_what_ifs,
    floor_share,
)

DATA_FILE = Path(__file__).resolve().parent.parent / "data" / "cmc.toml"


@dataclass(frozen=True)
class Element:
    """A straight force element from an MC1 point (MC1 frame) to a fixed point (world)."""

    name: str
    group: str  # the ligament or muscle it belongs to
    mc1_point: np.ndarray  # [m], MC1 frame (origin at the COM)
    fixed_point: np.ndarray  # [m], trapezium frame
    source: str
    fixed_bone: str = "trapezium"


@dataclass(frozen=True, eq=False)
class CmcModel:
    """The CMC1 multibody model (build it with :func:`build_cmc_model`).

    Attributes:
        com_ref: MC1 centre of mass at the reference position [m].
        mass: [kg]; inertia: principal moments [kg m^2] about the MC1 frame axes.
        mc1_cartilage: the MC1's articular cartilage surface (MC1 frame), the active contact
            surface; trapezium: the trapezium's (world), passive.
        law: the contact law; ligaments, muscles: the force elements.
        lig_k: per ligament element, CSA / CSA_avg x c [N/m^2]; lig_c: c [N/m^2];
            csa_avg_mm2: CSA_avg [mm^2]; lig_prestrain: the ligaments' strain at the
            reference beyond eq. 12's (0: the paper's model; a what-if); muscle_anchor: where
            the muscle lines' fixed ends sit (:data:`fivelink.cmc.whatif.MUSCLE_ANCHORS`).
        f_max, ia, c1, c2: per muscle element [N], [-], passive law coefficients;
            muscle_length: the muscle belly's length l_m = l_f / i_a [m] (eq. 6), over which
            a length change of the element is the muscle's strain (:mod:`.muscle`).
        meshes: bone meshes (world, reference position) for display.
    """

    com_ref: np.ndarray
    mass: float
    inertia: np.ndarray
    mc1_cartilage: TriMesh
    trapezium: ContactSurface | QuadricSurface
    law: FoundationLaw
    ligaments: tuple[Element, ...]
    lig_k: np.ndarray
    lig_c: float
    csa_avg_mm2: float
    muscles: tuple[Element, ...]
    f_max: np.ndarray
    ia: np.ndarray
    muscle_length: np.ndarray  # per muscle element: the belly length l_f / i_a [m]
    c1: np.ndarray
    c2: np.ndarray
    muscle_groups: tuple[str, ...]  # the paper's muscle names, in order of first element
    meshes: dict[str, TriMesh]
    data: dict
    geometry: CmcGeometry
    pcsa_set: str = TENDON_PCSA_SETS[0]
    lig_prestrain: float = 0.0
    muscle_anchor: str = "paper"
    muscle_strain: str = "two"
    #: eq. 12's lower bound of each muscle element's force [N] (:data:`fivelink.cmc.whatif.MUSCLE_FLOORS`)
    muscle_floor: np.ndarray | None = None
    muscle_floor_rule: str = "numerical"
    surfaces: str = "saddle"
    saddle: Saddle | None = None
    #: eq. 1's constants for the C right-hand side: c L [Pa], both layers [m], and the
    #: tangent continuation's start strain, force and slope (fivelink.tissue.contact.log_law)
    law_params: tuple[float, ...] = ()

    @property
    def elements(self) -> tuple[Element, ...]:
        return (*self.ligaments, *self.muscles)

    @cached_property
    def _points(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.array([e.mc1_point for e in self.elements]),
            np.array([e.fixed_point for e in self.elements]),
        )

    @cached_property
    def muscle_optimal(self) -> np.ndarray:
        """Muscle element lengths at the reference position [m]: the active force's optimum
        (see :mod:`fivelink.cmc.muscle`)."""
        _, _, length = self.lines(np.eye(3), self.com_ref)
        return length[len(self.ligaments) :]

    @cached_property
    def base(self) -> np.ndarray:
        """The MC1 base: its cartilage's vertex centroid (MC1 frame) [m], whose displacement
        decides a dislocation (:data:`fivelink.cmc.sim.DISLOCATED_MM`)."""
        return self.mc1_cartilage.vertices.mean(axis=0)

    def base_at(self, rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
        """The MC1 base in the trapezium frame [m] with the MC1 at a pose."""
        return rotation @ self.base + position

    @cached_property
    def _active(self) -> ActiveSurface:
        return ActiveSurface.of(self.mc1_cartilage)

    def lines(self, rotation: np.ndarray, position: np.ndarray):
        """World MC1 attachment points (n, 3), unit directions toward the fixed points (n, 3)
        and lengths (n,) of every element (ligaments first) at a pose."""
        mc1, b = self._points
        a = mc1 @ rotation.T + position
        d = b - a
        length = np.linalg.norm(d, axis=1)
        return a, d / length[:, None], length

    def contact(self, rotation: np.ndarray, position: np.ndarray):
        if isinstance(self.trapezium, QuadricSurface):
            return self.trapezium.contact(self._active, rotation, position, self.law, position)
        return contact_wrench(
            self._active, rotation, position, self.trapezium, self.law, position, sampled=True
        )


def _extreme(vertices: np.ndarray, direction, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    d /= np.linalg.norm(d)
    return vertices[np.argmax(vertices @ d)] + np.asarray(shift, dtype=float) * MM


def _near(mesh: TriMesh, other: TriMesh, within: float) -> np.ndarray:
    """The vertices of ``mesh`` within ``within`` [m] of ``other``'s."""
    return mesh.vertices[near_vertices(mesh, other, within)]


#: A "joint"-anchored line keeps at least this length [m].
MIN_LINE = 1e-3


def _spans(t: Table, key: str, a: np.ndarray, b: np.ndarray) -> None:
    """A force element's ends [m] at least :data:`MIN_LINE` apart (a zero-length line has no
    direction: SVD did not converge in the start search)."""
    gap = float(np.linalg.norm(b - a))
    if gap < MIN_LINE:
        raise t.fail(
            key,
            f"the element's ends are {gap / MM:.3g} mm apart; a line of action needs at least "
            f"{MIN_LINE / MM:g} mm",
        )


def _law_params(c: float, h: float) -> tuple[float, ...]:
    from ..tissue.contact import LOG_LAW_LENGTH, LOG_LAW_LINEAR_FROM

    x0 = LOG_LAW_LINEAR_FROM
    return (c * LOG_LAW_LENGTH, 2.0 * h, x0, float(-np.log1p(-x0)), 1.0 / (1.0 - x0))


def _near_joint(moving: np.ndarray, fixed: np.ndarray, joint: np.ndarray, reach: float):
    """The paper's muscle element on the tendon line ``moving`` -> ``fixed`` [m]: its ends
    ``reach`` [m] either side of the line's point nearest ``joint``, each kept within the
    tendon's own segment (a tendon point nearer the joint is the element's end)."""
    span = fixed - moving
    length = float(np.linalg.norm(span))
    u = span / length
    t = float(np.clip((joint - moving) @ u, 0.0, length))
    t0, t1 = max(t - reach, 0.0), min(t + reach, length)
    if t1 - t0 < MIN_LINE:  # the joint's point at an end of a short segment
        t0, t1 = max(min(t0, length - MIN_LINE), 0.0), min(max(t1, MIN_LINE), length)
    return moving + t0 * u, moving + t1 * u


def _spread(moving: np.ndarray, fixed: np.ndarray, n: int, width: float) -> np.ndarray:
    """Offsets (n, 3) [m] of ``n`` parallel elements spread evenly over ``width`` [m] across
    the line, along the MC1's long axis (+y) made square to it: symmetric about the line, so
    that their resultant at equal tension is the line's."""
    if n == 1 or width == 0.0:
        return np.zeros((n, 3))
    u = (fixed - moving) / np.linalg.norm(fixed - moving)
    w = np.array([0.0, 1.0, 0.0]) - u[1] * u
    w /= np.linalg.norm(w)
    return np.outer(np.linspace(-0.5, 0.5, n) * width, w)


#: The largest ligament element cross-section [mm^2]: the MC1 base's articular area (160 mm^2,
#: cmc.toml [contact.saddle] patch_area_mm2 and its source): a ligament across the joint is
#: no thicker than the joint (1e308 gave an infinite stiffness and NaN forces).
MAX_LIGAMENT_CSA_MM2 = 160.0
#: The largest shift of a direction-rule attachment [mm]: the MC1 base is ~15 mm across.
MAX_SHIFT_MM = 20.0


def _direction(t: Table, key: str) -> np.ndarray:
    """A direction vector (any non-zero length: the rule normalises it)."""
    v = t.vector(key, 3)
    scale = float(np.abs(v).max())
    if scale == 0.0:
        raise t.fail(key, "a direction must not be zero")
    return v / scale


def build_cmc_model(
    pcsa_set: str = TENDON_PCSA_SETS[0],
    geometry: str | Path | None = None,
    *,
    ligament_prestrain: float | None = None,
    muscle_anchor: str | None = None,
    surfaces: str | None = None,
    muscle_strain: str | None = None,
    trapezium_convex: str | None = None,
    muscle_floor: str | None = None,
) -> CmcModel:
    """The model from ``data/cmc.toml``, the bones (the shipped myo-sim set, or a geometry
    directory: :mod:`fivelink.cmc.geometry`) and fivelink's tendons (their lines across the
    CMC). Built once per PCSA set and geometry contents (an edited directory is rebuilt).
    ``ligament_prestrain`` (a what-if; default the geometry's ``[ligaments] prestrain``, else
    cmc.toml's 0, the paper's): every ligament's strain at the reference beyond eq. 12's.
    The what-ifs' choices are :mod:`fivelink.cmc.whatif`'s registries (checked first:
    :func:`~fivelink.cmc.whatif.check_what_ifs`). ``muscle_anchor``: one of
    :data:`~fivelink.cmc.whatif.MUSCLE_ANCHORS` (default cmc.toml's ``"paper"``); ``surfaces``:
    one of :data:`~fivelink.cmc.whatif.SURFACES` (default the geometry's ``[contact]
    surfaces``, else cmc.toml's ``"saddle"``); ``muscle_strain``: one of
    :data:`~fivelink.cmc.whatif.MUSCLE_STRAINS` (cmc.toml's ``[muscles] strain``, see there);
    ``trapezium_convex``: which motion runs along the trapezium's convexity, one of
    :data:`fivelink.cmc.saddle.CONVEX_ALONG` (default cmc.toml's ``[contact.saddle]
    trapezium_convex``, "flexion-extension"); ``muscle_floor``: one of
    :data:`~fivelink.cmc.whatif.MUSCLE_FLOORS` (default cmc.toml's ``[muscles] eq12_floor``,
    "numerical")."""
    check_what_ifs(
        ligament_prestrain=ligament_prestrain,
        muscle_anchor=muscle_anchor,
        surfaces=surfaces,
        muscle_strain=muscle_strain,
        trapezium_convex=trapezium_convex,
        muscle_floor=muscle_floor,
    )
    if geometry is None:
        return _build(
            pcsa_set,
            None,
            "",
            ligament_prestrain,
            muscle_anchor,
            surfaces,
            muscle_strain,
            trapezium_convex,
            muscle_floor,
        )
    try:
        d = Path(geometry).resolve(strict=True)
    except (OSError, RuntimeError) as exc:  # missing, or a symlink loop
        raise DataFileError(Path(geometry), f"cannot be read as a geometry directory ({exc})") from None
    return _build(
        pcsa_set,
        d,
        _fingerprint(d),
        ligament_prestrain,
        muscle_anchor,
        surfaces,
        muscle_strain,
        trapezium_convex,
        muscle_floor,
    )


def _fingerprint(directory: Path) -> str:
    """A hash of every file the geometry directory's model reads (its geometry.toml and the
    meshes it names, wherever they are: the cache key), not of every STL under it."""
    import hashlib

    from ..tissue.geometry import input_files
    from .geometry import BONES

    h = hashlib.sha256()
    for f in input_files(directory, tuple(BONES), "CMC1"):
        h.update(str(f).encode())
        h.update(f.read_bytes())
    return h.hexdigest()


@cache
def _build(
    pcsa_set: str,
    directory: Path | None,
    _fingerprint: str,
    prestrain: float | None,
    anchor: str | None,
    surfaces: str | None,
    strain_reading: str | None,
    trapezium_convex: str | None = None,
    floor_rule: str | None = None,
) -> CmcModel:
    from ..io import load_tendons

    geo = default_geometry() if directory is None else load_cmc_geometry(directory)
    raw = read_toml(DATA_FILE)
    check_keys(raw, CMC_DATA, DATA_FILE)  # a misspelt key is an error, not a default
    root = Table(DATA_FILE, raw)
    mesh = geo.meshes
    ct = root.table("contact")

    def contact_number(key: str) -> float:
        t = geo.contact if geo.contact is not None and geo.contact.has(key) else ct
        return t.number(key, positive=key != "smooth")

    def bounded(key: str, lo: float, hi: float, why: str) -> float:
        v = contact_number(key)
        if not lo <= v <= hi:
            where = geo.contact if geo.contact is not None and geo.contact.has(key) else ct
            raise where.fail(key, f"must be {lo:g} to {hi:g} mm ({why}), got {v:g}")
        return v

    # bounds from anatomy (the searches below take no limit otherwise: 1e-300 mm hung)
    within = bounded("articular_within_mm", 0.5, 20.0, "a bone's articular region lies within a "
                     "few mm of the other bone; 20 mm is the whole MC1 base") * MM  # fmt: skip
    h = bounded("cartilage_mm", 0.05, 5.0, "human cartilage is 0.1-3 mm thick; Koff 2003 gives "
                "0.7-0.8 mm at this joint") * MM  # fmt: skip
    smooth_value = contact_number("smooth")
    if smooth_value != int(smooth_value):
        where = geo.contact if geo.contact is not None and geo.contact.has("smooth") else ct
        raise where.fail("smooth", f"must be a whole number of smoothing passes, got {smooth_value:g}")
    smooth = int(smooth_value)
    mc1, trap = mesh["metacarpal"], mesh["trapezium"]
    # the solid's centroid where the mesh is closed (a user's segmentation), else the vertex
    # centroid (the shipped decimated meshes are open)
    com = mass_properties(mc1, 1.0)[0] if open_edges(mc1) == 0 else mc1.vertices.mean(axis=0)
    mc1_patch = articular_patch(mc1, trap, within)
    trap_patch = articular_patch(trap, mc1, within)
    if len(mc1_patch.faces) == 0 or len(trap_patch.faces) == 0:
        raise DataFileError(
            geo.directory or DATA_FILE,
            f"no articular faces: the trapezium and first metacarpal are not within "
            f"{within / MM:g} mm of each other at the reference posture",
        )
    surf = surfaces or (
        geo.contact.str("surfaces", sorted(SURFACES))
        if geo.contact is not None and geo.contact.has("surfaces")
        else ct.str("surfaces", sorted(SURFACES))
    )
    saddle = None
    if surf == "saddle":
        saddle = build_saddle(
            SaddleSpec.of(ct.table("saddle"), trapezium_convex), trap_patch, mc1_patch
        )
        mc1_cart, trap_cart = saddle.mc1, saddle.trapezium
        half = saddle.spec.thickness_mm / 2 * MM  # eq. 1's h: 2 h is both layers
    else:
        mc1_cart = dilate(mc1_patch, h, smooth)
        trap_cart = dilate(trap_patch, h, smooth)
        half = h
    body = root.table("body")
    mass = body.number("mass_g", positive=True) * 1e-3
    inertia = np.asarray(body.vector("inertia_kg_mm2", 3), dtype=float) * 1e-6
    # ligaments
    lt = root.table("ligaments")
    c_lig = lt.number("c_N_per_mm2", positive=True) * 1e6  # N/m^2
    csa_avg = lt.number("csa_avg_mm2", positive=True)
    if prestrain is None:
        dir_lig = geo.ligament_table
        ltab = dir_lig if dir_lig is not None and dir_lig.has("prestrain") else lt
        prestrain = ltab.number("prestrain")
        if not 0.0 <= prestrain <= MAX_PRESTRAIN:
            raise ltab.fail("prestrain", f"must be 0 to {MAX_PRESTRAIN:g}, got {prestrain:g}")
    base = _near(mc1, trap, within + 6 * MM)
    fixed_near = {
        "trapezium": _near(trap, mc1, within + 6 * MM),
        "second_metacarpal": _near(mesh["second_metacarpal"], mc1, 15 * MM),
    }
    ligs, lig_k = [], []
    for e in geo.ligaments if geo.ligaments is not None else lt.tables("element"):
        bone = e.str("fixed_bone", sorted(fixed_near))
        if e.has("mc1_point_mm") or e.has("fixed_point_mm"):
            a = e.point_mm("mc1_point_mm") * MM
            b = e.point_mm("fixed_point_mm") * MM
        else:
            shift = e.vector("mc1_shift_mm", 3)
            if np.abs(shift).max() > MAX_SHIFT_MM:
                raise e.fail("mc1_shift_mm", f"a shift on the MC1 base is at most {MAX_SHIFT_MM:g} mm")
            a = _extreme(base, _direction(e, "mc1_dir"), shift)
            b = _extreme(fixed_near[bone], _direction(e, "fixed_dir"))
        _spans(e, "fixed_point_mm" if e.has("fixed_point_mm") else "fixed_dir", a, b)
        name = e.str("name")
        ligs.append(Element(name, name.split("_")[0], a - com, b, e.str("source"), bone))
        csa = e.number("csa_mm2", positive=True)
        if csa > MAX_LIGAMENT_CSA_MM2:
            raise e.fail(
                "csa_mm2",
                f"{csa:g} mm^2 is more than the joint's articular area ({MAX_LIGAMENT_CSA_MM2:g} "
                "mm^2); a CMC ligament is a few mm^2 (the paper's average 7.27)",
            )
        lig_k.append(csa / csa_avg * c_lig)
    # muscles: fivelink's tendon line across the CMC
    mt = root.table("muscles")
    s_max = mt.number("s_max_N_per_mm2", positive=True) * 1e6  # N/m^2
    at0, at30 = (
        mt.number("passive_at_zero", positive=True),
        mt.number("passive_at_30", positive=True),
    )
    anchor = anchor or mt.str("anchor", sorted(MUSCLE_ANCHORS))
    strain_reading = strain_reading or mt.str("strain", sorted(MUSCLE_STRAINS))
    joint = trap_cart.vertices.mean(axis=0)
    tendons = {t.name: t for t in load_tendons()}
    muscles, f_max, ia, groups, fibre = [], [], [], [], []
    reach = mt.number("reach_mm", positive=True) * MM
    names = [e.str("name") for e in mt.tables("element")]
    if geo.muscles is not None and set(geo.muscles) - set(names):
        bad = sorted(set(geo.muscles) - set(names))[0]
        raise DataFileError(
            geo.directory or DATA_FILE,
            f"[muscles.{bad}]: not a muscle of the model; valid: {', '.join(names)}",
        )
    for e in mt.tables("element"):
        t = tendons[e.str("tendon", sorted(tendons))]
        pts = [t.point(n) for b in t.blocks for n in b.points]
        cross = next(
            k
            for k in range(len(pts) - 1)
            if pts[k].body == "trapezium" and pts[k + 1].body != "trapezium"
        )
        fixed, moving = pts[cross].position, pts[cross + 1].position
        line = f"fivelink tendon {t.name}: {pts[cross].name} -> {pts[cross + 1].name}"
        n = int(e.number("elements", positive=True))
        name = e.str("name")
        own = geo.muscles.get(name) if geo.muscles is not None else None
        if own is not None:  # the geometry's own line for this muscle
            moving = own.point_mm("mc1_point_mm") * MM
            fixed = own.point_mm("fixed_point_mm") * MM
            _spans(own, "fixed_point_mm", moving, fixed)
            line = own.str("source")
        if anchor == "joint":
            span = fixed - moving
            u = span / np.linalg.norm(span)
            t_near = float(np.clip((joint - moving) @ u, MIN_LINE, np.linalg.norm(span)))
            fixed = moving + t_near * u
            line += f"; fixed end moved along the line to {t_near / MM:.1f} mm, nearest the joint"
        elif anchor == "paper":
            moving, fixed = _near_joint(moving, fixed, joint, reach)
            line += (
                f"; the element: {reach / MM:g} mm either side of the line's point nearest the "
                "joint (cmc.toml [muscles] reach_mm)"
            )
        spread = e.number("spread_mm") * MM if e.has("spread_mm") else 0.0
        offsets = _spread(moving, fixed, n, spread)
        groups.append(name)
        for k in range(n):
            muscles.append(
                Element(
                    f"{name}_{k + 1}" if n > 1 else name,
                    name,
                    moving + offsets[k] - com,
                    fixed + offsets[k],
                    f"{line}; " + e.str("ia_source"),
                )
            )
            f_max.append(t.pcsa[pcsa_set] * s_max / n)
            ia.append(e.number("ia", positive=True))
            fibre.append(e.number("fibre_mm", positive=True) * MM)
    c1, c2 = hill.passive_coefficients(np.array(f_max), at0, at30)
    floor_rule = floor_rule or mt.str("eq12_floor", sorted(MUSCLE_FLOORS))
    floor = np.array(f_max) * floor_share(floor_rule, at0)
    return CmcModel(
        com_ref=com,
        mass=mass,
        inertia=inertia,
        mc1_cartilage=TriMesh(mc1_cart.vertices - com, mc1_cart.faces),
        trapezium=ContactSurface(trap_cart) if saddle is None else QuadricSurface.of(saddle),
        law=log_law(ct.number("c_N_per_mm3", positive=True) * 1e9, half),
        law_params=_law_params(ct.number("c_N_per_mm3", positive=True) * 1e9, half),
        ligaments=tuple(ligs),
        lig_k=np.array(lig_k),
        lig_c=c_lig,
        csa_avg_mm2=csa_avg,
        muscles=tuple(muscles),
        f_max=np.array(f_max),
        ia=np.array(ia),
        muscle_length=np.array(fibre) / np.array(ia),
        c1=np.asarray(c1),
        c2=np.asarray(c2),
        muscle_groups=tuple(groups),
        meshes={
            "trapezium": trap,
            "metacarpal": mc1,
            "second_metacarpal": mesh["second_metacarpal"],
            "mc1_cartilage": mc1_cart,
            "trapezium_cartilage": trap_cart,
        },
        data=raw,
        geometry=geo,
        pcsa_set=pcsa_set,
        lig_prestrain=float(prestrain),
        muscle_anchor=anchor,
        muscle_strain=strain_reading,
        muscle_floor=floor,
        muscle_floor_rule=floor_rule,
        surfaces=surf,
        saddle=saddle,
    )
