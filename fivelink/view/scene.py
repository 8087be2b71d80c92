"""The 3D scene of a solved posture as plain data: named items in the trapezium frame [m].

Bones as tapered cylinders between their landmarks, the five hinge axes, the tendon paths
sampled along their blocks (B, E, F arcs, not chords), the load, and the CMC, MP and IP
reactions (force: single-headed arrow, moment: double-headed arrow). ``viz`` renders it with
meshcat; tests inspect it directly. Paths are ``fivelink/...`` names, e.g.
``fivelink/reactions/cmc/force``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import blocks
from ..model import body_placements, dof_axes, point_in_world
from ..spec import BALL_DOFS, SURFACE_NAMES
from ..study import Outcome
from ..units import MM, N_MM
from .arrows import Arrow, make_arrow, nice_scale

AXIS_COLOURS = {
    "cmc_fe": 0xE41A1C,
    "cmc_aa": 0x377EB8,
    "mp_fe": 0x4DAF4A,
    "mp_aa": 0x984EA3,
    "ip_fe": 0xFF7F00,
}
FORCE_COLOUR = 0x00C8FF  #: reaction forces (single-headed)
MOMENT_COLOUR = 0xFF00C8  #: reaction moments (double-headed)
LOAD_COLOUR = 0x00E040  #: the applied load
BONE_COLOUR = 0xE8DCC8
INACTIVE_COLOUR = 0xA0A0A0
PARALYSED_COLOUR = 0x5030A0  #: tendons of paralysed (removed) muscles
BALL_COLOUR = 0x606060  #: centre of a spherical CMC
ARROW_SIZE: dict[str, float] = {
    "shaft_radius": 1.0 * MM,
    "head_length": 6.0 * MM,
    "head_radius": 2.6 * MM,
}

#: Bones drawn between two landmarks, with default radii at the two ends [m] (the model
#: file's [display.bone_radii_mm] overrides them).
BONES = {
    "metacarpal": ("mc1_base_surface", "mc1_head_surface", 7.0 * MM, 6.0 * MM),
    "proximal_phalanx": ("p1_base_surface", "p1_head_surface", 6.0 * MM, 4.5 * MM),
    "distal_phalanx": ("p2_base_surface", "tip", 5.0 * MM, 3.5 * MM),
}


@dataclass(frozen=True)
class Segment:
    """A tapered cylinder from ``start`` to ``end`` (a bone)."""

    start: np.ndarray
    end: np.ndarray
    radius_start: float
    radius_end: float
    colour: int
    opacity: float = 1.0


@dataclass(frozen=True)
class Ball:
    centre: np.ndarray
    radius: float
    colour: int
    opacity: float = 1.0


@dataclass(frozen=True)
class Polyline:
    points: np.ndarray  # (n, 3) [m]
    colour: int
    opacity: float = 1.0
    width: float = 1.0  # relative line width (force-scaled for tendons)


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh: vertices (n, 3) [m] and faces (k, 3) (vertex indices)."""

    vertices: np.ndarray
    faces: np.ndarray
    colour: int
    opacity: float = 1.0


@dataclass(frozen=True)
class ArrowItem:
    arrow: Arrow
    colour: int
    vector: np.ndarray  # the physical vector drawn (N or N·m), trapezium frame


@dataclass(frozen=True)
class Scene:
    """Named items plus what the legend must say."""

    items: dict[str, object]
    force_scale_n_per_mm: float
    moment_scale_nmm_per_mm: float
    load_scale_n_per_mm: float
    title: str
    legend: tuple[tuple[str, int], ...] = field(default_factory=tuple)
    centre: np.ndarray = field(default_factory=lambda: np.zeros(3))


def tendon_polyline(pm, tendon, placements, axis_pts, axis_dirs) -> np.ndarray:
    """World points [m] along a tendon's blocks at a posture (arcs sampled)."""
    thumb = pm.thumb

    def w(name):
        p = tendon.point(name)
        return point_in_world(thumb, placements, p.body, p.position)

    pieces: list[np.ndarray] = []
    for b in tendon.blocks:
        if b.kind == "A":
            pts = np.array([w(n) for n in b.points])
        elif b.kind == "E":
            # bulge away from the joint it crosses (a spherical CMC: from its centre)
            j = thumb.dof_names.index(b.joint) if b.joint in thumb.dof_names else 0
            pts = blocks.sample_e(w(b.points[0]), w(b.points[1]), axis_pts[j])
        elif b.kind == "B":
            j = thumb.dof_names.index(b.joint)
            pts = blocks.sample_b(
                w(b.before), w(b.points[0]), w(b.points[1]), w(b.after), axis_pts[j], axis_dirs[j]
            )
        elif b.kind == "W":
            assert b.axis is not None and b.radius is not None
            pts = blocks.sample_w(
                w(b.points[0]), w(b.points[1]), w(b.axis[0]), w(b.axis[1]), b.radius
            )
        else:
            pts = blocks.sample_f(w(b.before), w(b.points[0]), w(b.points[1]), w(b.after))
        pieces.append(pts if not pieces else pts[1:])
    return np.vstack(pieces)


def _force_colour(fraction: float) -> int:
    """Yellow (little force) to red (the largest)."""
    f = min(max(fraction, 0.0), 1.0)
    r, g, b = 255, int(round(220 * (1 - f))), 0
    return (r << 16) | (g << 8) | b


FORCE_SET_COLOUR = 0x2070FF  #: the feasible tip force set


def with_force_set(scene: Scene, vertices_n: np.ndarray, at: np.ndarray) -> Scene:
    """The scene with the feasible tip force set drawn as a polytope at the load point ``at``
    [m], on the scene's reaction-force scale (1 mm = ``force_scale_n_per_mm`` N)."""
    import dataclasses

    from scipy.spatial import ConvexHull

    hull = ConvexHull(vertices_n)
    pts = at + vertices_n * (MM / scene.force_scale_n_per_mm)
    items = dict(scene.items)
    items["fivelink/force_set"] = Mesh(pts, hull.simplices, FORCE_SET_COLOUR, 0.35)
    legend = (
        *scene.legend,
        (f"feasible tip forces (1 mm = {scene.force_scale_n_per_mm:g} N)", FORCE_SET_COLOUR),
    )
    return dataclasses.replace(scene, items=items, legend=legend)


def build_scene(result: Outcome) -> Scene:
    """The scene of a solved posture (see module docstring)."""
    pm = result.paths
    sol = result.solved()
    prob = sol.problem
    thumb = pm.thumb
    skel = thumb.skeleton
    placements = body_placements(thumb, prob.q)
    axis_pts, axis_dirs = dof_axes(thumb, placements)
    items: dict[str, object] = {}

    def lm(name):
        mark = skel.landmarks[name]
        return point_in_world(thumb, placements, mark.body, mark.position)

    for bone, (a, b, ra, rb) in BONES.items():
        ra, rb = skel.bone_radii.get(bone, (ra, rb))
        items[f"fivelink/bones/{bone}"] = Segment(lm(a), lm(b), ra, rb, BONE_COLOUR, 0.35)
    if not thumb.spherical:  # an interposition arthroplasty excises the trapezium
        items["fivelink/bones/trapezium"] = Ball(
            lm("trapezium_distal_surface") + np.array([0, 6 * MM, 0]),
            skel.bone_radii.get("trapezium", (7 * MM, 7 * MM))[0],
            BONE_COLOUR,
            0.35,
        )
    for j, name in enumerate(thumb.dof_names):
        if name in BALL_DOFS:
            continue
        half = 18 * MM
        items[f"fivelink/axes/{name}"] = Polyline(
            np.array([axis_pts[j] - half * axis_dirs[j], axis_pts[j] + half * axis_dirs[j]]),
            AXIS_COLOURS[name],
            1.0,
            2.0,
        )
    if thumb.spherical:
        items["fivelink/axes/cmc_ball"] = Ball(axis_pts[0], 3 * MM, BALL_COLOUR, 0.8)
    forces = dict(zip(prob.muscles, sol.forces, strict=True))
    fmax = max(sol.forces.max(), 1e-12)
    for tendon in pm.tendons:
        f = forces.get(tendon.name, 0.0)
        pts = tendon_polyline(pm, tendon, placements, axis_pts, axis_dirs)
        if tendon.name in prob.removed:  # paralysed: not "inactive"
            items[f"fivelink/tendons/{tendon.name}"] = Polyline(pts, PARALYSED_COLOUR, 0.8, 1.0)
        elif f > 1e-6:
            items[f"fivelink/tendons/{tendon.name}"] = Polyline(
                pts, _force_colour(f / fmax), 1.0, 1.0 + 4.0 * f / fmax
            )
        else:
            items[f"fivelink/tendons/{tendon.name}"] = Polyline(pts, INACTIVE_COLOUR, 0.3, 1.0)
    # scales: the largest reaction force and moment each about 35 mm long
    rx = result.reactions
    fscale = nice_scale(max(float(np.linalg.norm(r.force)) for r in rx.values()), 35.0)  # N per mm
    mscale = nice_scale(
        max(float(np.linalg.norm(r.moment)) / N_MM for r in rx.values()), 35.0
    )  # N·mm per mm
    lscale = nice_scale(max(prob.load_n, 1e-9), 20.0)
    for name in SURFACE_NAMES:
        r = rx[name]
        fa = make_arrow(r.centre, r.force, MM / fscale, **ARROW_SIZE)  # type: ignore[arg-type]
        ma = make_arrow(r.centre, r.moment, MM / (mscale * N_MM), double=True, **ARROW_SIZE)  # type: ignore[arg-type]
        if fa is not None:
            items[f"fivelink/reactions/{name}/force"] = ArrowItem(fa, FORCE_COLOUR, r.force)
        if ma is not None:
            items[f"fivelink/reactions/{name}/moment"] = ArrowItem(ma, MOMENT_COLOUR, r.moment)
    la = prob.applied
    load_arrow = make_arrow(la.point - la.force * MM / lscale, la.force, MM / lscale, **ARROW_SIZE)  # type: ignore[arg-type]
    if load_arrow is not None:
        items["fivelink/load"] = ArrowItem(load_arrow, LOAD_COLOUR, la.force)
    legend = (
        tuple((f"axis {n}", c) for n, c in AXIS_COLOURS.items() if n in thumb.dof_names)
        + ((("spherical CMC centre", BALL_COLOUR),) if thumb.spherical else ())
        + (
            (f"reaction force (1 mm = {fscale:g} N)", FORCE_COLOUR),
            (f"reaction moment, double head (1 mm = {mscale:g} N·mm)", MOMENT_COLOUR),
            (f"load {prob.load_n:g} N (1 mm = {lscale:g} N)", LOAD_COLOUR),
            *(
                ((f"paralysed: {', '.join(prob.removed)}", PARALYSED_COLOUR),)
                if prob.removed
                else ()
            ),
            ("tendon: yellow -> red = more force; grey = inactive", 0xFF6E00),
        )
    )
    title = f"{prob.posture}, {prob.load_n:g} N load, solver {sol.solver}" + (
        f", {result.scenario}" if result.scenario != "intact" else ""
    )
    centre = lm("mc1_head_surface")
    return Scene(items, fscale, mscale, lscale, title, legend, centre)
