"""The free scaphoid among five fixed bones: its wrench, two integrators, the paper's checks.

* :func:`wrench`: cartilage contact with each neighbour (Blankevoort, eq. 1-4), the ligament
  fibres' insertion and wrap forces (eq. 5-8) and gravity, about the centre of mass.
* :func:`simulate`: all bones fixed at a posture but the scaphoid (paper sec. II-C), which
  starts at rest there. Two integrators:

  - ``bdf`` (default): Newton-Euler of the 3 g scaphoid with the tissue's viscous drag
    (``tissue.toml``, an estimate), SciPy's stiff, error-controlled BDF.
  - ``euler``: the paper's explicit forward Euler at 0.01 s with its penalty factor 0.005.
    The paper does not define its penalty method. fivelink's reading: the steps are
    quasi-static (inertia dropped: the scaphoid moves at the drag's terminal speed under the
    net wrench, which the paper's slow motions, 5 mm in 15 s, imply), and inter-penetration
    is resisted by the cartilage law scaled by the penalty factor. Explicit Euler at 0.01 s
    is unstable on the full cartilage stiffness for either form (a 3 g body on ~2e4 N/m:
    period ~2.4 ms); the scaled contact is stable.

  The fibres' wrapped paths are re-solved every ``update_s`` of simulated time (warm-started);
  between updates their wrap contacts move with their bones (:mod:`.fibres`).
* Motion is reported as the paper does: the total helical-axis motion from start to end, the
  translation along the axis [mm] and the rotation about it [deg], the axis oriented with a
  non-negative component along the carpus's radial direction (+ rotation: the scaphoid
  flexes, for the flexion-extension axis; + translation: radially).
* ``dislocated``: the centre of mass ends more than ``dislocated_mm`` from its start.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidValue
from ..tissue import freebody
from ..tissue.body import cross, helical_axis
from ..units import MM
from .fibres import Fibres, status
from .geometry import BONES
from .model import I_S, CarpusModel, build_carpus_model, placements

#: gravity directions by name: anatomical components [radial, distal, palmar] of the carpus
GRAVITY = {
    "palmar": (0.0, 0.0, 1.0),
    "dorsal": (0.0, 0.0, -1.0),
    "radial": (1.0, 0.0, 0.0),
    "ulnar": (-1.0, 0.0, 0.0),
    "distal": (0.0, 1.0, 0.0),
    "proximal": (0.0, -1.0, 0.0),
}
METHODS = ("bdf", "euler")


def _carpal_frame(model: CarpusModel, posture: str) -> np.ndarray:
    """The capitate's rotation at a posture (the hand's frame: gravity names refer to it; the
    kinematics' wrist posture is the capitate's, which moves with the third metacarpal)."""
    return model.geometry.postures[posture]["capitate"].rotation


def gravity_vector(model: CarpusModel, posture: str, direction: str | None) -> np.ndarray:
    """The scaphoid's weight [N] pointing ``direction`` of the carpus at ``posture``."""
    if direction in (None, "none", "off"):
        return np.zeros(3)
    if direction not in GRAVITY:
        raise InvalidValue(
            f"unknown gravity direction {direction!r}; valid: {', '.join(GRAVITY)}, none"
        )
    g = model.tissue["simulation"]["gravity_m_s2"]
    return (
        model.mass
        * g
        * (_carpal_frame(model, posture) @ model.geometry.anatomical(GRAVITY[direction]))
    )


@dataclass(frozen=True)
class Wrench:
    force: np.ndarray  # [N], common frame
    moment: np.ndarray  # [N m] about the centre of mass
    contact: dict[str, np.ndarray]  # neighbour -> contact force on the scaphoid [N]
    contact_area_mm2: float
    ligament: np.ndarray  # sum of the fibres' forces on the scaphoid [N]


def wrench(
    model: CarpusModel,
    rot: np.ndarray,
    tr: np.ndarray,
    fibres: Fibres | None,
    weight: np.ndarray,
    contact_scale: float = 1.0,
) -> Wrench:
    """The net force and moment on the scaphoid placed at (rot[I_S], tr[I_S])."""
    r_s, t_s = rot[I_S], tr[I_S]
    c = r_s @ model.com + t_s
    names = [name for name, _, _ in model.contacts]
    ks = [BONES.index(n) for n in names]
    f_c, m_c, area_m2, per_pair = model.contact_set.wrench(
        [rot[k].T @ r_s for k in ks],
        [rot[k].T @ (t_s - tr[k]) for k in ks],
        [rot[k] for k in ks],
        [tr[k] for k in ks],
        model.law,  # type: ignore[arg-type]
        c,
    )
    force = weight + contact_scale * f_c
    moment = contact_scale * m_c
    per = {n: contact_scale * per_pair[j] for j, n in enumerate(names)}
    area = area_m2 / MM**2
    lig = np.zeros(3)
    if fibres is not None and fibres.dynamic:
        world = fibres.via.world(rot, tr)
        length = fibres.via.lengths(world, len(fibres.dynamic))
        tension = model.tension(length, fibres.rest, fibres.k)
        fp = fibres.via.forces(world, tension)
        on = fibres.via.bone == I_S
        lig = fp[on].sum(axis=0)
        force += lig
        moment += cross(world[on] - c, fp[on]).sum(axis=0)
    return Wrench(force, moment, per, area, lig)


@dataclass(frozen=True)
class Simulation(freebody.Simulation):
    """A simulated scaphoid (times [s], poses, cost: the base record), its experiment, the
    total helical motion and the ligaments' state."""

    posture: str
    gravity: str
    ligaments: bool
    translation_mm: float
    rotation_deg: float
    displacement_mm: float  # of the centre of mass, start to end
    dislocated: bool
    status_start: dict[str, str]
    status_end: dict[str, str]
    contact_area_mm2: np.ndarray
    fibres: Fibres | None = None  # the fibres at the end (for the page)
    #: the fibres' wrapped-path re-solves, those that stopped at the iteration cap, and the
    #: largest node move of their last iteration [mm] (0 when all converged)
    resolves: int = 0
    resolves_unconverged: int = 0
    resolve_residual_mm: float = 0.0

    def to_dict(self) -> dict:
        return {
            "posture": self.posture,
            "gravity": self.gravity,
            "ligaments_on": self.ligaments,
            "method": self.method,
            "translation_mm": self.translation_mm,
            "rotation_deg": self.rotation_deg,
            "displacement_mm": self.displacement_mm,
            "dislocated": self.dislocated,
            "ligaments": self.status_end if self.ligaments else dict.fromkeys(self.status_end, "off"),
            "ligaments_at_start": self.status_start,
            "t_s": self.t.tolist(),
            "com_mm": (self.positions / MM).tolist(),
            "contact_area_mm2": self.contact_area_mm2.tolist(),
            **self.cost_dict(),
            "fibre_resolves": self.resolves,
            "fibre_resolves_unconverged": self.resolves_unconverged,
            "fibre_resolve_residual_mm": self.resolve_residual_mm,
        }


def helical(model: CarpusModel, posture: str, r0, c0, r1, c1) -> tuple[float, float]:
    """Total helical-axis motion from (r0, c0) to (r1, c1): translation along the axis [mm]
    and rotation about it [deg], the axis oriented radially (module docstring)."""
    radial = _carpal_frame(model, posture) @ model.geometry.directions["radial"]
    ax = helical_axis(r0, c0, r1, c1, min_angle=1e-12)
    if ax is None:
        d = c1 - c0
        n = d / max(np.linalg.norm(d), 1e-300)
        return float(np.linalg.norm(d) / MM) * (1 if n @ radial >= 0 else -1), 0.0
    sign = 1.0 if ax.direction @ radial >= 0 else -1.0
    return sign * ax.slide / MM, sign * float(np.degrees(ax.angle))


def simulate(
    model: CarpusModel | None = None,
    *,
    posture: str = "neutral",
    gravity: str | None = "palmar",
    ligaments: bool = True,
    t_end: float = 6.0,
    method: str = "bdf",
    n_out: int = 61,
    rtol: float = 1e-4,
    euler_step: float | None = None,
    penalty: float | None = None,
    progress: bool = False,
) -> Simulation:
    """Release the scaphoid at ``posture`` under its weight toward ``gravity`` (see the module
    docstring); ``ligaments``: with the fibres or without (the paper's neutral experiments).
    ``euler_step`` [s], ``penalty``: the Euler scheme's, instead of the paper's (tissue.toml)."""
    model = model or build_carpus_model()
    if posture not in model.geometry.postures:
        raise InvalidValue(
            f"unknown posture {posture!r}; valid: {', '.join(model.geometry.postures)}"
        )
    if method not in METHODS:
        raise InvalidValue(f"unknown method {method!r}; valid: {', '.join(METHODS)}")
    if not (np.isfinite(t_end) and t_end > 0):
        raise InvalidValue(f"--t-end must be a positive number of seconds, got {t_end}")
    if not isinstance(n_out, (int, np.integer)) or not 2 <= n_out <= 100_000:
        raise InvalidValue(f"n_out must be a whole number of output times from 2 to 100000, got {n_out!r}")
    sim = model.tissue["simulation"]
    weight = gravity_vector(model, posture, gravity)
    rot0, tr0 = placements(model, posture)
    r0 = rot0[I_S].copy()
    c0 = r0 @ model.com + tr0[I_S]
    fibres = Fibres.start(model, posture) if ligaments else None
    st0 = status(model, posture, fibres, rot0, tr0)
    body = freebody.FreeBody(model.mass, model.inertia, float(sim["drag_N_s_per_m"]))
    update = float(model.tissue["ligaments"]["update_s"])

    def net(_t, r, c, scale=1.0):
        rot, tr = placements(model, posture, r, c)
        wr = wrench(model, rot, tr, fibres, weight, scale)
        return wr.force, wr.moment

    def resolve(_t, r, c):
        if fibres is not None:
            fibres.resolve(*placements(model, posture, r, c))

    if method == "bdf":
        # pieces of update_s between the fibres' re-solves (one piece without fibres)
        edges = [0.0]
        while edges[-1] < t_end - 1e-12:
            edges.append(min(edges[-1] + update, t_end) if fibres is not None else t_end)
        run = freebody.integrate(
            body.rhs(net),
            body.state(r0, c0),
            np.linspace(0.0, t_end, n_out),
            method="BDF",
            rtol=rtol,
            atol=np.concatenate(
                [np.full(3, 1e-8), np.full(4, 1e-6), np.full(3, 1e-6), np.full(3, 1e-3)]
            ),
            pieces=edges,
            after_piece=resolve,
            progress=progress,
            what="the carpus",
        )
        rs = [r0, *run.rotations[1:]]  # the start's own matrix, not its quaternion's
    else:
        dt = float(sim["euler_step_s"]) if euler_step is None else float(euler_step)
        scale = float(sim["penalty"]) if penalty is None else float(penalty)
        run = freebody.drift(
            body,
            lambda t, r, c: net(t, r, c, scale),
            r0,
            c0,
            dt=dt,
            t_end=t_end,
            out_every=max(1, int(round((t_end / (n_out - 1)) / dt))),
            update_every=max(1, int(round(update / dt))),
            after_update=resolve,
            progress=progress,
            what="the carpus",
        )
        rs = list(run.rotations)
    cs = run.positions
    rots, pos = np.array(rs), np.array(cs)
    tmm, rdeg = helical(model, posture, r0, c0, rots[-1], pos[-1])
    disp = float(np.linalg.norm(pos[-1] - c0) / MM)
    rot_e, tr_e = placements(model, posture, rots[-1], pos[-1])
    areas = []
    for rr, cc in zip(rots, pos, strict=True):
        rot_k, tr_k = placements(model, posture, rr, cc)
        areas.append(wrench(model, rot_k, tr_k, None, np.zeros(3)).contact_area_mm2)
    return Simulation(
        t=run.t,
        rotations=rots,
        positions=pos,
        method=method,
        wall_s=run.wall_s,
        n_rhs=run.n_rhs,
        posture=posture,
        gravity=gravity or "none",
        ligaments=ligaments,
        translation_mm=tmm,
        rotation_deg=rdeg,
        displacement_mm=disp,
        dislocated=disp > float(sim["dislocated_mm"]),
        status_start=st0,
        status_end=status(model, posture, fibres, rot_e, tr_e),
        contact_area_mm2=np.array(areas),
        fibres=fibres,
        resolves=0 if fibres is None else fibres.resolves,
        resolves_unconverged=0 if fibres is None else fibres.unconverged,
        resolve_residual_mm=0.0 if fibres is None else fibres.worst_residual / MM,
    )


def parameter_check(model: CarpusModel | None = None) -> list[dict]:
    """Paper experiment 1: the net force and moment of contact and ligaments on the scaphoid
    at each posture, where it was imaged (no gravity)."""
    model = model or build_carpus_model()
    rows = []
    for posture in model.geometry.postures:
        rot, tr = placements(model, posture)
        fib = Fibres.start(model, posture)
        w = wrench(model, rot, tr, fib, np.zeros(3))
        st = status(model, posture, fib, rot, tr)
        rows.append(
            {
                "posture": posture,
                "force_N": float(np.linalg.norm(w.force)),
                "moment_Nmm": float(np.linalg.norm(w.moment) / MM),
                "contact_N": float(np.linalg.norm(sum(w.contact.values()))),
                "ligament_N": float(np.linalg.norm(w.ligament)),
                "contact_area_mm2": w.contact_area_mm2,
                "ligaments_active": sum(s != "slack" for s in st.values()),
            }
        )
    return rows
