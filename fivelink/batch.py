"""Many postures at once on the compiled kernel: ``solve_batch`` -> :class:`BatchResult`.

No Python loop per sample: the kernel evaluates, solves and applies the reaction maps for all
N samples in C on every core (OpenMP). Samples the exact kernel does not solve (near-
infeasible or degenerate) are re-solved by a general backend and marked ``fallback``; samples
no admissible forces balance are ``status == INFEASIBLE``. Nothing fails silently: every
sample has a status with its reason.
"""

from __future__ import annotations

import threading
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .criteria import Criterion
from .exceptions import InvalidValue
from .forces import ForceModel, ForceSettings, ScaledQP, settings_of
from .kernel import qp as kqp
from .kernel.engine import check_threads
from .paths import PathModel
from .problem import MAX_LOAD_N, check_load
from .spec import N_ANGLES, SURFACE_NAMES, Load, Posture
from .units import N_MM

#: Status codes of ``BatchResult.status`` and what they mean.
STATUS_REASONS: Mapping[int, str] = kqp.STATUS_REASONS
SOLVED, INFEASIBLE = kqp.SOLVED, kqp.INFEASIBLE


@dataclass(frozen=True)
class BatchResult:
    """Forces and reactions of N samples.

    Attributes:
        muscles: Column names of ``forces_N`` (= ``paths.names``; removed muscles carry 0).
        dof_names: The equilibrium DOFs.
        forces_N: Muscle forces (N, m) [N] (zeros where not ok).
        ok: Solved (N,).
        status: Status code per sample (N,); ``STATUS_REASONS[code]`` says why.
        residual_Nmm: Equilibrium residual max |R f + tau| (N,) [N·mm].
        reaction_forces_N: CMC, MP, IP reaction forces (N, 3, 3) [N], trapezium frame.
        reaction_moments_Nmm: Reaction moments about the surface centres (N, 3, 3) [N·mm].
        iterations: Newton iterations (N,).
        fallback: Solved by a general backend after the kernel did not converge (N,).
        compiled: The kernel ran compiled C (False: the interpreted fallback).
        surface_frames: Per sample the CMC, MP and IP joint frames (N, 3, 3, 3), columns
            x, y, z (z = the proximal bone's long axis); NaN where not evaluated.
    """

    muscles: tuple[str, ...]
    dof_names: tuple[str, ...]
    forces_N: np.ndarray
    ok: np.ndarray
    status: np.ndarray
    residual_Nmm: np.ndarray
    reaction_forces_N: np.ndarray
    reaction_moments_Nmm: np.ndarray
    iterations: np.ndarray
    fallback: np.ndarray
    compiled: bool
    surfaces: tuple[str, ...] = SURFACE_NAMES
    surface_frames: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.status)

    def reason(self, k: int) -> str:
        """Why sample k has its status."""
        return STATUS_REASONS[int(self.status[k])]

    def counts(self) -> dict[str, int]:
        """Reason -> number of samples."""
        codes, n = np.unique(self.status, return_counts=True)
        return {STATUS_REASONS[int(c)]: int(k) for c, k in zip(codes, n, strict=True)}


class SingleResult(NamedTuple):
    """One posture from :meth:`PostureSolver.__call__` (arrays are copies)."""

    status: int
    forces_N: np.ndarray  # (m,)
    reaction_forces_N: np.ndarray  # (3, 3): cmc, mp, ip x (x, y, z), trapezium frame
    reaction_moments_Nmm: np.ndarray  # (3, 3)
    residual_Nmm: float

    @property
    def ok(self) -> bool:
        return self.status == SOLVED


class KernelAnswer(NamedTuple):
    """One posture from :meth:`PostureSolver.answer`: the kernel's whole answer, as views
    into one private copy of the call's record (see ``Engine.single_call``)."""

    status: int
    iterations: int
    seconds: float  # wall time of the C call [s]
    views: dict[str, np.ndarray]  # outputs (n_out,), forces, mu, nu (m,), lam (n_dof,),
    # rforce (3, 3) [N], rmoment (3, 3) [N·mm], hinge (n_dof,) [N·m], residual (1,) [N·mm]


#: The record's parts an answer names (``Engine.record_views``).
_ANSWER = frozenset(
    ("outputs", "forces", "lam", "residual", "rforce", "rmoment", "mu", "nu", "hinge")
)


class PostureSolver:
    """A model, a load and the solve settings, prepared once; then one call per posture
    (:meth:`__call__`, the fastest path: one C call into preallocated buffers) or per batch
    (:meth:`batch`). Build with :func:`posture_solver`."""

    def __init__(self, paths, p, forces: ForceModel, check_range, threads) -> None:
        self.paths, self.p, self.forces = paths, p, forces
        self.h, self.ub = forces.h, forces.ub
        self.check_range, self.threads = check_range, threads
        # the single call's preallocated buffers, one set per thread: the C call releases the
        # GIL, so threads sharing one set would overwrite each other's postures and forces
        self._local = threading.local()

    def batch(
        self, q: np.ndarray, load_n: float | np.ndarray = 10.0, *, retry: bool = True
    ) -> BatchResult:
        """N postures (N, 5) [rad] at loads [N] (scalar or (N,)). ``retry=False`` leaves
        the samples the kernel did not solve as "not converged" instead of re-solving them
        with a general backend (tens of ms each on such near-degenerate samples)."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        if q.ndim != 2 or q.shape[1] != N_ANGLES:
            raise InvalidValue(f"q must have shape (N, {N_ANGLES}) [rad], got {q.shape}")
        n = q.shape[0]
        if np.ndim(load_n) == 0:
            load_n = check_load(load_n)
        elif np.shape(load_n) != (n,):
            raise InvalidValue(
                f"load_n must be a number or shape ({n},) [N], got {np.shape(load_n)}"
            )
        loads = np.broadcast_to(np.asarray(load_n, dtype=float), (n,)).copy()
        too_large = np.flatnonzero(np.isfinite(loads) & (loads > MAX_LOAD_N))
        if too_large.size:  # NaN or negative loads are per-sample statuses (NOT_FINITE)
            check_load(loads[too_large[0]])
        for a, what in ((self.p, "geometry"), (self.h, "pcsa"), (self.ub, "pcsa")):
            if a.ndim == 2 and a.shape[0] != n:
                raise InvalidValue(f"per-sample {what} has {a.shape[0]} rows for {n} postures")
        eng, skel = self.paths.engine, self.paths.thumb.skeleton
        raw = eng.solve_batch(
            q,
            skel.lower,
            skel.upper,
            self.check_range,
            self.p,
            loads,
            self.h,
            self.ub,
            self.threads,
        )
        status = raw["status"].astype(int)
        fallback = np.zeros(n, dtype=bool)
        redo = np.flatnonzero((status == kqp.NOT_CONVERGED) | (status == kqp.CHECK_FAILED))
        for k in redo if retry else redo[:0]:
            pk, hk, uk = (a if a.ndim == 1 else a[k] for a in (self.p, self.h, self.ub))
            res = _fallback(eng, q[k], pk, loads[k], hk, uk)
            if res is not None:
                (
                    status[k],
                    raw["forces"][k],
                    raw["rforce"][k],
                    raw["rmoment"][k],
                    raw["residual"][k],
                ) = res
                fallback[k] = status[k] == SOLVED
        return BatchResult(
            muscles=self.paths.names,
            dof_names=self.paths.thumb.dof_names,
            forces_N=raw["forces"],
            ok=status == SOLVED,
            status=status,
            residual_Nmm=raw["residual"],
            reaction_forces_N=raw["rforce"],
            reaction_moments_Nmm=raw["rmoment"],
            iterations=raw["iters"],
            fallback=fallback,
            compiled=eng.compiled,
            surface_frames=raw["frames"],
        )

    def _via_batch(self, q: np.ndarray, load_n: float) -> SingleResult:
        r = self.batch(np.asarray(q, dtype=float)[None], load_n)
        return SingleResult(
            int(r.status[0]),
            r.forces_N[0],
            r.reaction_forces_N[0],
            r.reaction_moments_Nmm[0],
            float(r.residual_Nmm[0]),
        )

    def answer(self, q: np.ndarray, load_n: float) -> KernelAnswer | None:
        """The compiled kernel's whole answer at one posture q (5,) [rad] and load_n [N],
        both already checked by the caller; None without a compiled kernel or with
        per-sample inputs. Safe to call from several threads at once."""
        if self.p.ndim == 2 or self.h.ndim == 2 or not self.paths.engine.compiled:
            return None
        rich = getattr(self._local, "rich", None)
        eng = self.paths.engine
        if rich is None:
            rich = self._local.rich = eng.single_call(
                self.paths.thumb.skeleton, self.check_range, self.p, self.h, self.ub,
                record=True,
            )  # fmt: skip
        call, buf = rich
        buf["q"][:] = q
        buf["load"][0] = load_n
        start = time.perf_counter()
        call()
        seconds = time.perf_counter() - start
        record = buf["record"].copy()
        record.flags.writeable = False  # shared by the outcome's objects: read-only
        return KernelAnswer(
            int(buf["status"][0]), int(buf["iters"][0]), seconds, eng.record_views(record, _ANSWER)
        )

    def __call__(self, q: np.ndarray, load_n: float = 10.0) -> SingleResult:
        """One posture q (5,) [rad] at load_n [N] (checked as :func:`solve_batch` checks
        them). Safe to call from several threads at once."""
        q = np.asarray(q, dtype=float)
        if q.shape != (N_ANGLES,):
            raise InvalidValue(f"q must have shape ({N_ANGLES},) [rad], got {q.shape}")
        load_n = check_load(load_n)
        if self.p.ndim == 2 or self.h.ndim == 2 or not self.paths.engine.compiled:
            return self._via_batch(q, load_n)
        single = getattr(self._local, "single", None)
        if single is None:
            single = self._local.single = self.paths.engine.single_call(
                self.paths.thumb.skeleton, self.check_range, self.p, self.h, self.ub
            )
        call, buf = single
        buf["q"][:] = q
        buf["load"][0] = load_n
        call()
        st = int(buf["status"][0])
        if st in (kqp.NOT_CONVERGED, kqp.CHECK_FAILED):
            return self._via_batch(q, load_n)
        return SingleResult(
            st,
            buf["forces"][0].copy(),
            buf["rforce"][0].copy(),
            buf["rmoment"][0].copy(),
            float(buf["residual"][0]),
        )


def posture_solver(
    paths: PathModel,
    *,
    posture: Posture | None = None,
    load: Load | None = None,
    pcsa_set: str | None = None,
    sigma_max: float | None = None,
    without: Sequence[str] | None = None,
    pcsa_scale: Mapping[str, float] | None = None,
    criterion: str | Criterion | None = None,
    geometry: np.ndarray | None = None,
    pcsa: np.ndarray | None = None,
    allow_out_of_range: bool = False,
    threads: int | None = None,
    settings: ForceSettings | None = None,
) -> PostureSolver:
    """Prepare the solve of a model under a load (see :func:`solve_batch` for the
    arguments; ``settings`` or the separate force options, as :func:`build_problem` takes
    them); per-sample ``geometry`` (N, P) and ``pcsa`` (N, m) fix N."""
    fs = settings_of(
        settings,
        pcsa_set=pcsa_set,
        criterion=criterion,
        sigma_max=sigma_max,
        without=without,
        pcsa_scale=pcsa_scale,
    )
    if load is None:
        if posture is None or posture.load is None:
            raise InvalidValue("the batch solver needs a posture with a [load] table, or load=")
        load = posture.load
    if not fs.crit.quadratic:
        from .criteria import CRITERIA

        quadratic = ", ".join(n for n, c in CRITERIA.items() if c.quadratic)
        raise InvalidValue(
            f"the batch kernel solves quadratic criteria ({quadratic}); "
            f"'{fs.crit.name}' goes through fivelink.solve one posture at a time"
        )
    threads = None if threads is None else check_threads(threads)
    forces = ForceModel.of(paths, fs, pcsa)
    p = paths.geometry(load) if geometry is None else paths.engine.geometry(geometry).vector
    return PostureSolver(paths, p, forces, not allow_out_of_range, threads)


def solve_batch(
    paths: PathModel, q: np.ndarray, *, load_n: float | np.ndarray = 10.0, **settings: Any
) -> BatchResult:
    """Solve N postures in one call.

    Args:
        paths: The model.
        q: Posture angles (N, 5) [rad], ``JOINT_NAMES`` order (a spherical CMC takes its
            orientation from the two CMC angles).
        load_n: Load magnitude [N], a scalar or (N,).
        **settings: ``posture`` (gives the load's point and direction) or ``load``;
            ``settings`` (a :class:`~fivelink.forces.ForceSettings`) or ``pcsa_set``,
            ``sigma_max`` [N/cm^2], ``without``, ``pcsa_scale``, ``criterion``; per-sample ``geometry`` (N, P) [m] (``paths.geometry(load)`` is the
            template, layout in :mod:`fivelink.kernel.layout`) and ``pcsa`` (N, m) [m^2];
            ``allow_out_of_range``; ``threads`` (default: every core).
    """
    if np.ndim(load_n) == 0:
        check_load(float(np.asarray(load_n)))
    return posture_solver(paths, **settings).batch(q, load_n)


def _fallback(eng, q, p, load_n, h, ub):
    """One sample the kernel did not solve: NNLS verdict, then a general backend, refined
    and checked. (status, forces, reaction forces, moments, residual), or None."""
    from .exceptions import SolverFailed
    from .solvers import closest_balance, fallback_solve
    from .tolerances import feasibility_tolerance

    out = eng.evaluate(q, p)
    R, d = out.equilibrium(load_n)  # noqa: N806
    keep = ub > 0.0
    qp = ScaledQP(R=R[:, keep], d=d, h=h[keep], ub=ub[keep])
    _, resid = closest_balance(qp)
    if np.max(np.abs(resid), initial=0.0) > feasibility_tolerance(d):
        return (
            kqp.INFEASIBLE,
            np.zeros(len(h)),
            np.full((3, 3), np.nan),
            np.full((3, 3), np.nan),
            np.nan,
        )
    try:
        with warnings.catch_warnings():  # "may be inaccurate": fallback_solve's checks decide
            warnings.simplefilter("ignore")
            solved, *_ = fallback_solve(qp)
    except SolverFailed:
        return None
    residual = float(np.max(np.abs(qp.R @ solved - qp.d), initial=0.0))
    x = np.zeros(len(h))
    x[keep] = solved
    f, mo = out.reaction_maps.apply(x, load_n)
    return SOLVED, x, f, mo / N_MM, residual
