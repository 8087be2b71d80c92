"""Start, forward dynamics and the paper's experiments for the CMC1 model.

* :func:`equilibrium_start` (paper eq. 12): the bounded linear least-squares element forces
  (9 ligament + 11 muscle elements; ligaments >= 0, muscles >= their passive force at zero
  strain) that balance the contact force and moment at the reference position give the
  ligaments' rest lengths (eq. 4 inverted; divided by 1 + the model's what-if prestrain, 0
  in the paper's model) and the muscles' initial strains (eq. 8 inverted);
  then a static equilibrium search over the 6-DOF pose with all activations zero (a damped
  settling, then least squares on the net wrench); the remaining force and moment are
  reported.
* :func:`simulate`: Newton-Euler of the free MC1 (position, unit quaternion, velocity, body
  angular velocity; :class:`~fivelink.tissue.freebody.FreeBody`), integrated by SciPy's
  error-controlled ``solve_ivp`` (:func:`~fivelink.tissue.freebody.integrate`): ``RK45`` by default
  (measured: at the paper's tolerance 5e-5 the system is not stiff: LSODA stays in its
  non-stiff mode and takes 3.7x longer, Radau 3.5x; all agree to 0.01 deg), or ``LSODA``,
  ``Radau``, ``BDF`` as asked; the paper: DASSL, 5e-5, maximum step 1e-4 s.
  Orientation reported as the paper does: x-z-y (intrinsic) Euler angles of the MC1 frame in
  the trapezium frame, signed so that + is abduction (about x), flexion (about z) and
  pronation (about y, the volar side turning ulnarly).
The paper's experiments and the fixed-axis comparison: :mod:`.experiments`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InvalidValue
from ..tissue import diskcache, freebody
from ..tissue.body import cross, rotvec_to_matrix
from ..tissue.contact import ContactSurface, GridField
from ..units import MM
from . import muscle as hill
from .model import CmcModel, build_cmc_model

#: A simulation counts as dislocated once the MC1 base (its cartilage's centroid) is this far
#: from its start [mm]: fivelink's criterion, a third of the articular surface's width and
#: well above the joint's translations in vivo: at maximal pinch the MC1 translates 0.8 +- 0.6
#: mm volarly and 0.9 +- 0.8 mm ulnarly on the trapezium (4D CT of 12 volunteers: Inaba et al.
#: 2023, Skeletal Radiol, doi:10.1007/s00256-023-04387-4); the centre of its contact area moves
#: up to 4.1 mm between circumduction poses (4D CT of one volunteer, Clin Orthop Relat Res
#: 2014;472:1106, PMC3940763).
DISLOCATED_MM = 5.0
#: The output interval [s]: the angles are sampled at least this often (the MC1 oscillates
#: at tens of hertz under some muscles: 10 ms samples would alias it).
SAMPLE_S = 2e-3
#: The window at the end of a run over which the tables report the mean and the oscillation's
#: amplitude [s].
TAIL_S = 0.1
#: Dynamic relaxation of the equilibrium search: damping rate [1/s] and duration [s].
SETTLE_DAMPING = 300.0
SETTLE_S = 1.0


@dataclass(frozen=True)
class Start:
    """The equilibrium start: rest lengths, reference lengths, pose and residual."""

    lig_rest: np.ndarray  # [m]
    muscle_ref: np.ndarray  # muscle element length at zero passive strain (eq. 8) [m]
    element_forces: np.ndarray  # eq. 12's solution [N]
    eq12_residual_n: float  # |A F + w0| of eq. 12 (force rows) [N]
    rotation: np.ndarray
    position: np.ndarray
    residual_force_n: float  # net force on MC1 at the start pose [N]
    residual_moment_nmm: float  # net moment [N mm]
    moved_mm: float  # equilibrium search: distance from the reference position
    base_moved_mm: float  # the MC1 base (cartilage centroid) from the reference [mm]
    contact_force_n: float  # the articular contact at the start pose [N]
    eq12_residual_nmm: float = 0.0  # eq. 12's moment rows left unbalanced [N mm]

    @property
    def seated(self) -> bool:
        """The start keeps the joint together: the articular surfaces in contact and the MC1
        base within :data:`DISLOCATED_MM` of the reference (else the search found the MC1
        off the trapezium, where every element is slack)."""
        return self.contact_force_n > 0.0 and self.base_moved_mm <= DISLOCATED_MM

    def unseated_message(self) -> str:
        return (
            f"the equilibrium start does not seat the MC1 on the trapezium (its base "
            f"{self.base_moved_mm:.1f} mm from the reference, contact {self.contact_force_n:.2f}"
            " N): the geometry does not hold it"
        )


def wrench(
    model: CmcModel,
    start: Start | None,
    rotation: np.ndarray,
    position: np.ndarray,
    activation: np.ndarray,
    *,
    lig_rest: np.ndarray | None = None,
    muscle_ref: np.ndarray | None = None,
):
    """Net force [N] and moment about the COM [N m] on MC1 (world frame), and the pieces."""
    contact = model.contact(rotation, position)
    a, u, length = model.lines(rotation, position)
    nl = len(model.ligaments)
    rest = lig_rest if lig_rest is not None else start.lig_rest  # type: ignore[union-attr]
    ref = muscle_ref if muscle_ref is not None else start.muscle_ref  # type: ignore[union-attr]
    f_lig = model.lig_k * np.maximum(length[:nl] - rest, 0.0) ** 2
    # the muscles' strains: the element's length change over the muscle belly's length
    strain = (length[nl:] - ref) / model.muscle_length  # eq. 8, from eq. 12's rest length
    strain_active = (
        strain  # the paper's single strain
        if model.muscle_strain == "one"
        else (length[nl:] - model.muscle_optimal) / model.muscle_length  # from the reference
    )
    f_mus = hill.active(strain_active, model.ia, model.f_max, activation) + hill.passive(
        strain, model.c1, model.c2
    )
    tension = np.concatenate([f_lig, f_mus])
    vec = u * tension[:, None]
    force = contact.force + vec.sum(axis=0)
    moment = contact.moment + cross(a - position, vec).sum(axis=0)
    return force, moment, contact, tension


_STARTS: dict[int, tuple[CmcModel, Start]] = {}


def equilibrium_start(model: CmcModel) -> Start:
    """Paper eq. 12, then a static equilibrium search (see module docstring); computed once
    per model, and kept on disk with the trapezium's contact grid (:func:`start_cache_file`)."""
    hit = _STARTS.get(id(model))
    if hit is None or hit[0] is not model:
        path = start_cache_file(model)
        cached = diskcache.load(path)
        start, grid = cached.get("start"), cached.get("grid")
        gridded = isinstance(model.trapezium, ContactSurface)  # else exact, no grid
        if isinstance(start, Start) and (isinstance(grid, GridField) or not gridded):
            if isinstance(model.trapezium, ContactSurface) and isinstance(grid, GridField):
                model.trapezium.adopt(grid)
        else:
            start = _start(model)
            diskcache.store(
                path, {"start": start, "grid": model.trapezium.sampled() if gridded else None}
            )
        hit = (model, start)
        _STARTS[id(model)] = hit
    return hit[1]


def start_cache_file(model: CmcModel) -> Path:
    """The disk cache of ``model``'s start, named by a hash of every number the start derives
    from (bones' cartilage, elements, laws, inertia; the contact law sampled), the code that
    computes it and SciPy's version."""
    import scipy

    here = Path(__file__).resolve().parent
    law = model.law(np.linspace(0.0, 2.0, 9) * 1e-3, np.ones(9), None)
    key = diskcache.digest(
        model.mc1_cartilage.vertices,
        model.mc1_cartilage.faces,
        model.trapezium.mesh.vertices,
        model.trapezium.mesh.faces,
        *(x for e in model.elements for x in (e.mc1_point, e.fixed_point)),
        model.lig_k,
        model.lig_prestrain,
        model.f_max,
        model.ia,
        model.muscle_length,
        model.muscle_strain,
        model.muscle_floor,
        model.c1,
        model.c2,
        model.com_ref,
        model.inertia,
        model.mass,
        law,
        here / "sim.py",
        here.parent / "tissue" / "freebody.py",
        here.parent / "tissue" / "body.py",
        here / "muscle.py",
        here / "model.py",
        here.parent / "tissue" / "contact.py",
        here / "saddle.py",
        scipy.__version__,
    )
    return diskcache.cache_path(f"cmc-start-{key}.pkl")


def _start(model: CmcModel) -> Start:
    from scipy.optimize import least_squares, lsq_linear

    r0, p0 = np.eye(3), model.com_ref.copy()
    c0 = model.contact(r0, p0)
    a, u, length = model.lines(r0, p0)
    mat = np.vstack([u.T, np.cross(a - p0, u).T])  # (6, 20)
    w0 = np.concatenate([c0.force, c0.moment])
    nl = len(model.ligaments)
    lower = np.zeros(len(u))
    # a muscle's passive force is positive at any length (whatif.MUSCLE_FLOORS)
    lower[nl:] = model.muscle_floor if model.muscle_floor is not None else 1e-3 * model.f_max
    sol = lsq_linear(mat, -w0, bounds=(lower, np.inf), method="bvls", tol=1e-12)
    f = np.maximum(sol.x, lower)
    lig_rest = (length[:nl] - np.sqrt(f[:nl] / model.lig_k)) / (1.0 + model.lig_prestrain)
    strain0 = hill.strain_for_passive(f[nl:], model.c1, model.c2)
    muscle_ref = length[nl:] - strain0 * model.muscle_length
    eq12 = float(np.linalg.norm((mat @ f + w0)[:3]))
    eq12_m = float(np.linalg.norm((mat @ f + w0)[3:]) / MM)
    zero = np.zeros(len(model.muscles))
    # static equilibrium: settle the free MC1 with viscous damping (dynamic relaxation) from
    # the reference position, then polish the pose by least squares on the net wrench
    from types import SimpleNamespace

    from scipy.spatial.transform import Rotation

    fast = _fast_rhs(model, SimpleNamespace(lig_rest=lig_rest, muscle_ref=muscle_ref))  # type: ignore[arg-type]

    def net(rv, p):
        """The net force and moment at a pose given by a rotation vector (C where it can)."""
        if fast is not None:
            x, y, z, w = Rotation.from_rotvec(rv).as_quat()
            return fast.wrench(np.concatenate([p, [w, x, y, z], np.zeros(6)]), zero)
        rot = rotvec_to_matrix(rv)
        fo, mo, _, _ = wrench(model, None, rot, p, zero, lig_rest=lig_rest, muscle_ref=muscle_ref)
        return fo, mo

    # damping ~ critical for the contact's stiffness (an artificial settling, not the model)
    p_settled, rv_settled = freebody.relax(
        net,
        p0,
        mass=model.mass,
        inertia=float(model.inertia.mean()),
        damping=SETTLE_DAMPING,
        duration=SETTLE_S,
    )
    x0 = np.concatenate([(p_settled - p0) / MM, rv_settled])

    def resid(x):
        fo, mo = net(x[3:], p0 + x[:3] * MM)
        return np.concatenate([fo, mo / (10 * MM)])  # moments per 10 mm lever, as forces

    ls = least_squares(resid, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000, x_scale="jac")
    x = ls.x if np.linalg.norm(ls.fun) < np.linalg.norm(resid(x0)) else x0
    rot = rotvec_to_matrix(x[3:])
    pos = p0 + x[:3] * MM
    fo, mo, c, _ = wrench(model, None, rot, pos, zero, lig_rest=lig_rest, muscle_ref=muscle_ref)
    ls_x = x
    return Start(
        lig_rest,
        muscle_ref,
        f,
        eq12,
        rot,
        pos,
        float(np.linalg.norm(fo)),
        float(np.linalg.norm(mo) / MM),
        float(np.linalg.norm(ls_x[:3])),
        float(np.linalg.norm(model.base_at(rot, pos) - model.base_at(r0, p0)) / MM),
        float(np.linalg.norm(c.force)),
        eq12_m,
    )


def require_seated(start: Start) -> None:
    """A :class:`FivelinkError` unless ``start`` seats the MC1 (:attr:`Start.seated`)."""
    if not start.seated:
        from ..exceptions import FivelinkError

        raise FivelinkError(
            start.unseated_message() + "; no simulation from it (`fivelink cmc check` says why)"
        )


def euler_xzy_deg(rotation: np.ndarray) -> tuple[float, float, float]:
    """(abduction, flexion, pronation) [deg] of an MC1 rotation (see module docstring)."""
    from scipy.spatial.transform import Rotation

    ax, az, ay = Rotation.from_matrix(rotation).as_euler("XZY", degrees=True)
    # + about x turns the distal MC1 (-y) ulnarly (-z): adduction; + about z volarly: flexion
    return float(-ax), float(az), float(ay)


@dataclass(frozen=True)
class Simulation(freebody.Simulation):
    """A forward simulation of the MC1 (times [s], poses, cost: the base record), the angles
    and the joint's state per time."""

    abduction_deg: np.ndarray
    flexion_deg: np.ndarray
    pronation_deg: np.ndarray
    origin_mm: np.ndarray  # (n, 3): MC1 frame origin (COM) displacement from the start [mm]
    activations: Mapping[str, float]
    contact_force_n: np.ndarray
    contact_area_mm2: np.ndarray
    base_moved_mm: np.ndarray  # (n,): the MC1 base (cartilage centroid) from its start [mm]

    @property
    def dislocated_at(self) -> float | None:
        """The first output time [s] at which the MC1 base is more than
        :data:`DISLOCATED_MM` from its start (None: never)."""
        bad = np.flatnonzero(self.base_moved_mm > DISLOCATED_MM)
        return float(self.t[bad[0]]) if bad.size else None

    def tail(self, key: str, window: float = TAIL_S) -> tuple[float, float, float]:
        """An angle ``key`` (e.g. ``"flexion_deg"``) over the last ``window`` [s] before any
        dislocation: (its last value, its mean, its oscillation's amplitude = half its range)
        [deg]."""
        return super().tail(key, window)

    @property
    def intact(self) -> slice:
        """The samples before a dislocation."""
        k = self.dislocated_at
        return slice(None) if k is None else slice(0, int(np.searchsorted(self.t, k)))

    def to_dict(self) -> dict:
        return {
            "t_s": self.t.tolist(),
            "abduction_deg": self.abduction_deg.tolist(),
            "flexion_deg": self.flexion_deg.tolist(),
            "pronation_deg": self.pronation_deg.tolist(),
            "origin_mm": self.origin_mm.tolist(),
            "contact_force_N": self.contact_force_n.tolist(),
            "base_moved_mm": self.base_moved_mm.tolist(),
            "dislocated_at_s": self.dislocated_at,
            "activations": dict(self.activations),
            **self.cost_dict(),
            "method": self.method,
        }


def _fast_rhs(model: CmcModel, start: Start):
    """The C right-hand side (:mod:`.fast`) for a saddle model, or None (no compiler, the
    bones' surfaces, or ``FIVELINK_CMC_NUMPY=1``: the NumPy code below, the same numbers)."""
    import os

    from .saddle import QuadricSurface

    if os.environ.get("FIVELINK_CMC_NUMPY") == "1" or not isinstance(
        model.trapezium, QuadricSurface
    ):
        return None
    from .fast import FastRhs, library

    lib = library()
    return None if lib is None else FastRhs(lib, model, start)


def ramp(t0: float, slope: float, top: float = 1.0) -> Callable[[float], float]:
    """Activation 0 until t0, then rising at ``slope`` [1/s] to ``top``."""
    return lambda t: min(max((t - t0) * slope, 0.0), top)


def simulate(
    model: CmcModel | None = None,
    activations: Mapping[str, float | Callable[[float], float]] | None = None,
    *,
    t_end: float = 0.5,
    rtol: float = 5e-5,
    max_step: float = 1e-3,
    method: str = "RK45",
    n_out: int | None = None,
    progress: bool = False,
    stop_at_dislocation: bool = True,
) -> Simulation:
    """Simulate the free MC1 from the equilibrium start. ``activations``: the paper's muscle
    name (AD, APB, OP, FPB, FPL, EPL, EPB, APL) -> a constant or a function of time [s]; the
    others stay 0 (the CLI ramps each named muscle as the paper: 0 at 0.1 s, 3.3 /s). A run
    ends at the first output time at which the MC1 has dislocated (:attr:`Simulation.
    dislocated_at`) unless ``stop_at_dislocation`` is False. ``n_out``: output times, evenly
    spaced from 0 to ``t_end`` (default: every :data:`SAMPLE_S`)."""
    model = model or build_cmc_model()
    start = equilibrium_start(model)
    require_seated(start)
    acts = dict(activations or {})
    bad = [m for m in acts if m not in model.muscle_groups]
    if bad:
        raise InvalidValue(
            f"unknown CMC muscle {bad[0]!r}; valid: {', '.join(model.muscle_groups)}"
        )
    if not (np.isfinite(t_end) and t_end > 0):
        raise InvalidValue(f"--t-end must be a positive number of seconds, got {t_end}")
    funcs = {m: (v if callable(v) else (lambda _t, v=float(v): v)) for m, v in acts.items()}
    idx = {m: [k for k, e in enumerate(model.muscles) if e.group == m] for m in funcs}
    body = freebody.FreeBody(model.mass, model.inertia)

    def activation(t: float) -> np.ndarray:
        act = np.zeros(len(model.muscles))
        for m, f in funcs.items():
            act[idx[m]] = f(t)
        return act

    fast = _fast_rhs(model, start)
    if fast is not None:

        def rhs(t, y):
            return fast.rhs(y, activation(t))
    else:

        def net(t, rot, p):
            force, moment, _, _ = wrench(model, start, rot, p, activation(t))
            return force, moment

        rhs = body.rhs(net)

    y0 = body.state(start.rotation, start.position)
    if n_out is None:
        n_out = max(int(np.ceil(t_end / SAMPLE_S - 1e-9)), 1) + 1
    t_eval = np.linspace(0.0, t_end, n_out)
    atol = np.concatenate(
        [np.full(3, rtol * MM), np.full(4, rtol), np.full(3, rtol * MM), np.full(3, rtol)]
    )
    base0 = model.base_at(start.rotation, start.position)

    def base_mm(rot: np.ndarray, pos: np.ndarray) -> float:
        return float(np.linalg.norm(model.base_at(rot, pos) - base0) / MM)

    def dislocated(_t, rot, pos) -> bool:
        return base_mm(rot, pos) > DISLOCATED_MM

    # integrated from output time to output time, each piece starting with the last accepted
    # step, so that a dislocation (checked at each output time) ends the run there
    run = freebody.integrate(
        rhs,
        y0,
        t_eval,
        method=method,
        rtol=rtol,
        atol=atol,
        max_step=max_step,
        stop=dislocated if stop_at_dislocation else None,
        progress=progress,
        what="the CMC",
    )
    rots, pos = run.rotations, run.positions
    contacts = [model.contact(r, p) for r, p in zip(rots, pos, strict=True)]
    ang = np.array([euler_xzy_deg(start.rotation.T @ r) for r in rots])
    t_last = float(run.t[-1])
    return Simulation(
        t=run.t,
        rotations=rots,
        positions=pos,
        method=method,
        wall_s=run.wall_s,
        n_rhs=run.n_rhs,
        abduction_deg=ang[:, 0],
        flexion_deg=ang[:, 1],
        pronation_deg=ang[:, 2],
        origin_mm=(pos - start.position) / MM,
        activations={
            m: (float(v) if not callable(v) else float(v(t_last))) for m, v in acts.items()
        },
        contact_force_n=np.array([float(np.linalg.norm(c.force)) for c in contacts]),
        contact_area_mm2=np.array([c.area / MM**2 for c in contacts]),
        base_moved_mm=np.array([base_mm(r, p) for r, p in zip(rots, pos, strict=True)]),
    )
