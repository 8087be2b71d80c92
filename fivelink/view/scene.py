"""The 3D scene of a solved posture as plain data: named items in the trapezium frame [m].

Bones as meshes (myo-sim's, registered to the default skeleton: :mod:`.meshes`; tapered
cylinders between their landmarks for skeletons the meshes do not fit), the five hinge axes,
the tendons as tubes along their blocks (B, E, F, W arcs, not chords) whose radius and colour
encode force (with a colour bar in N), the load, the CMC, MP and IP reactions (force:
single-headed arrow, moment: double-headed arrow, drawn at least :data:`MIN_ARROW` long with
the true value in its label), an orientation triad, and labels for every muscle, hinge axis
and arrow. ``viz`` renders it with meshcat; tests inspect it directly. Paths are
``fivelink/...`` names, e.g. ``fivelink/reactions/cmc/force``. Several scenes compare when
they share one :class:`Scales` (:func:`common_scales`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import blocks
from ..colours import FORCE_STOPS, force_colour, muscle_colour
from ..model import body_placements, dof_axes, point_in_world
from ..spec import BALL_DOFS, SURFACE_NAMES
from ..study import Outcome
from ..units import MM, N_MM
from .arrows import Arrow, make_arrow, nice_scale
from .items import Ball, Label, Mesh, Polyline, Segment, Tube

#: Hinge axes: cool and dark colours, apart from the warm force colour map.
AXIS_COLOURS = {
    "cmc_fe": 0x1F4E9C,
    "cmc_aa": 0x7B3FA0,
    "mp_fe": 0x0F7B7B,
    "mp_aa": 0x5B6E2E,
    "ip_fe": 0x404040,
}
TRIAD_COLOUR = 0x303030
#: Tendon tube radius [m]: thin when idle, up to TUBE_MAX at the colour bar's maximum.
TUBE_MIN, TUBE_MAX = 0.35 * MM, 1.8 * MM
#: Shortest drawn reaction arrow [m] (a small moment stays readable; the label has its value).
MIN_ARROW = 8.0 * MM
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
class ColourBar:
    """A colour map from 0 to ``max_n``, in the unit its title names (N for the force bars;
    e.g. MPa for pressure); ``bands`` > 0: drawn as that many flat bands (items coloured in
    bands), else continuous."""

    title: str
    max_n: float
    stops: tuple[int, ...] = FORCE_STOPS
    bands: int = 0


@dataclass(frozen=True)
class Scales:
    """What arrow lengths and tendon colours mean: N per mm of reaction force arrow, N·mm
    per mm of moment arrow, N per mm of load arrow, N at the top of the tendon colour bar."""

    force_n_per_mm: float
    moment_nmm_per_mm: float
    load_n_per_mm: float
    tendon_max_n: float


def scales_of(result: Outcome) -> Scales:
    """The scales one solved posture would choose alone (its largest reaction force and
    moment about 35 mm long, its load 20 mm, its largest tendon force at the bar's top)."""
    rx = result.reactions
    sol = result.solved()
    return Scales(
        nice_scale(max(float(np.linalg.norm(r.force)) for r in rx.values()), 35.0),
        nice_scale(max(float(np.linalg.norm(r.moment)) / N_MM for r in rx.values()), 35.0),
        nice_scale(max(sol.problem.load_n, 1e-9), 20.0),
        nice_scale(max(float(sol.forces.max()), 1e-9), 1.0),
    )


def common_scales(results) -> Scales:
    """One set of scales for several solved postures (the largest of each), so that their
    scenes compare side by side."""
    each = [scales_of(r) for r in results]
    return Scales(
        max(s.force_n_per_mm for s in each),
        max(s.moment_nmm_per_mm for s in each),
        max(s.load_n_per_mm for s in each),
        max(s.tendon_max_n for s in each),
    )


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
    labels: tuple[Label, ...] = ()
    colourbar: ColourBar | None = None
    bones: str = "capsules"  # or "meshes"
    #: more colour bars beside the first (e.g. contact pressure beside tension)
    extra_bars: tuple[ColourBar, ...] = ()
    #: where the page's camera looks from, a direction in the scene's frame
    camera_direction: tuple[float, float, float] = (0.25, -0.4, -1.05)
    #: items the page's framing leaves out (they may run out of the picture)
    frame_exclude: tuple[str, ...] = ()
    #: items a page draws over everything else (the load arrow inside the task's object)
    on_top: tuple[str, ...] = ()


def tendon_polyline(pm, tendon, placements, axis_pts, axis_dirs) -> np.ndarray:
    """World points [m] along a tendon's blocks at a posture (arcs sampled)."""
    thumb = pm.thumb

    def w(name):
        p = tendon.point(name)
        return point_in_world(thumb, placements, p.body, p.position)

    pieces: list[np.ndarray] = []
    for b in tendon.blocks:
        pts = blocks.BLOCK_KINDS[b.kind].sample(b, w, thumb.dof_names, axis_pts, axis_dirs)
        pieces.append(pts if not pieces else pts[1:])
    return np.vstack(pieces)


def _force_colour(fraction: float) -> int:
    """The force colour map (light yellow: little force; dark red: the bar's maximum)."""
    return force_colour(fraction)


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


def _arrow(start, vector, scale, *, double: bool = False, min_length: float = 0.0):
    return make_arrow(
        start,
        vector,
        scale,
        double=double,
        min_length=min_length,
        shaft_radius=ARROW_SIZE["shaft_radius"],
        head_length=ARROW_SIZE["head_length"],
        head_radius=ARROW_SIZE["head_radius"],
    )


def build_scene(result: Outcome, scales: Scales | None = None) -> Scene:
    """The scene of a solved posture (see module docstring); ``scales`` shared with other
    scenes make them comparable (default: this posture's own, :func:`scales_of`)."""
    from .meshes import view_meshes

    pm = result.paths
    sol = result.solved()
    prob = sol.problem
    thumb = pm.thumb
    skel = thumb.skeleton
    placements = body_placements(thumb, prob.q)
    axis_pts, axis_dirs = dof_axes(thumb, placements)
    items: dict[str, object] = {}
    labels: list[Label] = []
    sc = scales or scales_of(result)

    def lm(name):
        mark = skel.landmarks[name]
        return point_in_world(thumb, placements, mark.body, mark.position)

    meshes = view_meshes(skel)
    if meshes is not None:
        for name, bm in meshes.items():
            if thumb.spherical and name == "trapezium":
                continue  # an interposition arthroplasty excises the trapezium
            pl = placements[thumb.body_index(bm.body)]
            local = bm.vertices - thumb.body_origin(bm.body)
            items[f"fivelink/bones/{name}"] = Mesh(
                local @ pl.rotation.T + pl.translation,
                bm.faces,
                BONE_COLOUR,
                0.55 if name in ("metacarpal", "proximal_phalanx", "distal_phalanx") else 0.3,
            )
    else:
        for bone, (a, b, ra, rb) in BONES.items():
            ra, rb = skel.bone_radii.get(bone, (ra, rb))
            items[f"fivelink/bones/{bone}"] = Segment(lm(a), lm(b), ra, rb, BONE_COLOUR, 0.35)
        if not thumb.spherical:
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
        end = axis_pts[j] + half * axis_dirs[j]
        items[f"fivelink/axes/{name}"] = Polyline(
            np.array([axis_pts[j] - half * axis_dirs[j], end]), AXIS_COLOURS[name], 1.0, 2.0
        )
        labels.append(
            Label(name, end + 1.5 * MM * axis_dirs[j], AXIS_COLOURS[name], "axes", 40.0,
                  hover=f"hinge axis {name}")
        )
    if thumb.spherical:
        items["fivelink/axes/cmc_ball"] = Ball(axis_pts[0], 3 * MM, BALL_COLOUR, 0.8)
        labels.append(Label("CMC ball centre", axis_pts[0] + 4 * MM, BALL_COLOUR, "axes", 45.0))
    forces = dict(zip(prob.muscles, sol.forces, strict=True))
    fbar = sc.tendon_max_n
    for tendon in pm.tendons:
        f = forces.get(tendon.name, 0.0)
        pts = tendon_polyline(pm, tendon, placements, axis_pts, axis_dirs)
        path = f"fivelink/tendons/{tendon.name}"
        if tendon.name in prob.removed:  # paralysed: not "inactive"
            items[path] = Tube(pts, TUBE_MIN, PARALYSED_COLOUR, 0.8)
            text = f"{tendon.name} (paralysed)"
        elif f > 1e-6:
            frac = min(f / fbar, 1.0)
            items[path] = Tube(pts, TUBE_MIN + (TUBE_MAX - TUBE_MIN) * frac, _force_colour(frac))
            text = f"{tendon.name} {f:.1f} N"
        else:
            items[path] = Tube(pts, TUBE_MIN, INACTIVE_COLOUR, 0.4)
            text = f"{tendon.name} 0 N"
        labels.append(
            Label(
                text,
                pts[len(pts) // 2],
                muscle_colour(tendon.name, pm.names),
                "muscles",
                # the active muscles first, the largest force first; idle ones last
                50.0 + 10.0 * min(f / fbar, 1.0) if f > 1e-6 else 20.0,
            )
        )
    rx = result.reactions
    for name in SURFACE_NAMES:
        r = rx[name]
        fa = _arrow(r.centre, r.force, MM / sc.force_n_per_mm, min_length=MIN_ARROW)
        ma = _arrow(
            r.centre,
            r.moment,
            MM / (sc.moment_nmm_per_mm * N_MM),
            double=True,
            min_length=MIN_ARROW,
        )
        if fa is not None:
            items[f"fivelink/reactions/{name}/force"] = ArrowItem(fa, FORCE_COLOUR, r.force)
            labels.append(
                Label(
                    f"{name.upper()} {np.linalg.norm(r.force):.0f} N",
                    fa.tip,
                    FORCE_COLOUR,
                    "reactions",
                    90.0,
                    hover=f"{name.upper()} joint reaction force",
                )
            )
        if ma is not None:
            items[f"fivelink/reactions/{name}/moment"] = ArrowItem(ma, MOMENT_COLOUR, r.moment)
            labels.append(
                Label(
                    f"{name.upper()} {np.linalg.norm(r.moment) / N_MM:.0f} N·mm",
                    ma.tip,
                    MOMENT_COLOUR,
                    "reactions",
                    80.0,
                    hover=f"{name.upper()} joint reaction moment",
                )
            )
    la = prob.applied
    lscale = sc.load_n_per_mm
    load_arrow = _arrow(la.point - la.force * MM / lscale, la.force, MM / lscale)
    if load_arrow is not None:
        items["fivelink/load"] = ArrowItem(load_arrow, LOAD_COLOUR, la.force)
        labels.append(
            Label(f"load {prob.load_n:g} N", load_arrow.start, LOAD_COLOUR, "task", 100.0)
        )
    from .objects import FRAME_EXCLUDE as TASK_FRAME_EXCLUDE
    from .objects import OBJECT_COLOUR, task_objects

    task_items, task_labels = task_objects(
        prob.posture, la.point, la.force, lm("tip") - lm("mc1_base_surface")
    )
    items.update(task_items)
    labels += task_labels
    # orientation triad beside the trapezium: volar (+x), proximal (+y), radial (+z)
    origin = lm("trapezium_distal_surface") + np.array([-10 * MM, 28 * MM, 22 * MM])
    for axis, word in zip(np.eye(3), ("volar", "proximal", "radial"), strict=True):
        arrow = _arrow(origin, axis, 12 * MM)
        assert arrow is not None
        items[f"fivelink/triad/{word}"] = ArrowItem(arrow, TRIAD_COLOUR, axis)
        labels.append(Label(word, arrow.tip + 1.5 * MM * axis, TRIAD_COLOUR, "orientation", 30.0))
    legend = (
        (("hinge axes (thin lines, labelled)", AXIS_COLOURS["cmc_fe"]),)
        + ((("spherical CMC centre", BALL_COLOUR),) if thumb.spherical else ())
        + (
            (f"reaction force (1 mm = {sc.force_n_per_mm:g} N)", FORCE_COLOUR),
            (
                f"reaction moment, double head (1 mm = {sc.moment_nmm_per_mm:g} N·mm, "
                f"at least {MIN_ARROW / MM:g} mm)",
                MOMENT_COLOUR,
            ),
            (f"load {prob.load_n:g} N (1 mm = {lscale:g} N)", LOAD_COLOUR),
            *(
                (("task object and finger (sizes estimated)", OBJECT_COLOUR),)
                if task_items
                else ()
            ),
            *(
                ((f"paralysed: {', '.join(prob.removed)}", PARALYSED_COLOUR),)
                if prob.removed
                else ()
            ),
            ("tendon: thicker, darker = more force; grey = idle", FORCE_STOPS[-1]),
        )
    )
    title = f"{prob.posture}, {prob.load_n:g} N load, solver {sol.solver}" + (
        f", {result.scenario}" if result.scenario != "intact" else ""
    )
    centre = lm("mc1_head_surface")
    return Scene(
        items,
        sc.force_n_per_mm,
        sc.moment_nmm_per_mm,
        lscale,
        title,
        legend,
        centre,
        tuple(labels),
        ColourBar("tendon force [N]", fbar),
        "meshes" if meshes is not None else "capsules",
        on_top=("fivelink/load",),
        frame_exclude=tuple(f"fivelink/task/{n}" for n in TASK_FRAME_EXCLUDE),
    )
