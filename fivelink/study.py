"""The study layer: scenarios (named sets of model edits), and running them over postures and
loads into one outcome record per (scenario, posture, load).

The pipeline below is the only place that strings the core together::

    Scenario.apply(skeleton, tendons) -> compile_paths -> build_problem -> solve -> joint_reactions

Every :class:`Outcome` carries the compiled paths it was solved on, so a result and its model
cannot be mismatched; ``ok`` tells a solved posture from one that no admissible muscle forces
balance, whose ``diagnosis`` names the unbalanced DOFs and the smallest residual.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from . import whatif
from .batch import SOLVED, PostureSolver, posture_solver
from .criteria import DEFAULT_CRITERION
from .exceptions import FivelinkError, InfeasibleLoad, SolverFailed, UnknownName
from .forces import ForceSettings
from .kernel.posture_map import NM_PER_NMM, PostureMap
from .model import build_thumb_model
from .paths import PathModel, compile_paths
from .problem import build_problem, checked_inputs, problem_at, problem_columns
from .reactions import JointReaction, joint_reactions, reactions_from
from .records import fast_init
from .solution import Solution
from .solvers import SOLVERS, kernel_solution, solve
from .solvers.exact import solved_status
from .spec import PCSA_SETS, Posture, Skeleton, Tendon

if TYPE_CHECKING:
    from .spec_whatif import Transfer

# --------------------------------------------------------------------------- scenarios


#: The force options a scenario takes as keywords (the fields of ForceSettings).
_FORCE_OPTIONS = ("without", "pcsa_scale", "criterion", "sigma_max", "pcsa_set")


@dataclass(frozen=True, init=False)
class Scenario:
    """A named set of edits of the intact model, and how its forces are found: a label, the
    model edits (transfers, axes), the force settings and the tip's contact options.

    Made as ``Scenario(label, without=..., pcsa_scale=..., criterion=..., sigma_max=...,
    pcsa_set=..., transfers=..., axes=..., friction=..., passive=...)`` or with
    ``settings=ForceSettings(...)`` in place of the five force options; the force options
    are validated once, here, into ``settings`` (``dataclasses.replace(scenario,
    without=...)`` edits them). The force options read back as attributes.

    Attributes:
        label: Column title ("intact", "low-median palsy", ...).
        transfers: Tendon transfers applied to the tendon set.
        axes: Hinge-axis perturbations, (joint, options of :func:`whatif.perturb_axis`).
        settings: How the forces are found (:class:`~fivelink.forces.ForceSettings`:
            capacity set, criterion, stress cap, paralysed and weakened muscles); what
            :func:`~fivelink.batch.solve_batch` and ``build_problem`` take.
        friction: Friction coefficient at the pad (0: the paper's frictionless load); above
            0 the optimizer also chooses the tangential part of the tip force inside the
            friction cone, the one of least squared stress.
        passive: Hinges whose passive structures may carry moment, up to the cited passive
            moment-angle relation's value (:mod:`fivelink.capacity.passive`; default none).
    """

    label: str
    transfers: tuple[Transfer, ...]
    axes: tuple[tuple[str, Mapping[str, object]], ...]
    settings: ForceSettings
    friction: float
    passive: tuple[str, ...]

    def __init__(
        self,
        label: str = "intact",
        *,
        transfers: Sequence[Transfer] = (),
        axes: Sequence[tuple[str, Mapping[str, object]]] = (),
        settings: ForceSettings | None = None,
        friction: float = 0.0,
        passive: Sequence[str] = (),
        **force_options: Any,
    ) -> None:
        unknown = sorted(set(force_options) - set(_FORCE_OPTIONS))
        if unknown:
            raise TypeError(
                f"Scenario() got an unexpected keyword argument '{unknown[0]}' (force options: "
                f"{', '.join(_FORCE_OPTIONS)})"
            )
        if settings is None:
            settings = ForceSettings(**force_options)
        elif force_options:  # dataclasses.replace(scenario, without=...) and the like
            settings = replace(settings, **force_options)
        for name, value in (
            ("label", label),
            ("transfers", tuple(transfers)),
            ("axes", tuple(axes)),
            ("settings", settings),
            ("friction", friction),
            ("passive", tuple(passive)),
        ):
            object.__setattr__(self, name, value)

    @property
    def without(self) -> tuple[str, ...]:
        """Paralysed muscles (no force): ``settings.without``."""
        return self.settings.without

    @property
    def pcsa_scale(self) -> Mapping[str, float]:
        """Muscle -> kept fraction of its PCSA: ``settings.pcsa_scale``."""
        return self.settings.pcsa_scale

    @property
    def criterion(self) -> str:
        """The criterion's name (``settings.crit`` is the object)."""
        return self.settings.crit.name

    @property
    def sigma_max(self) -> float | None:
        """Optional maximum muscle stress [N/cm^2]: ``settings.sigma_max``."""
        return self.settings.sigma_max

    @property
    def pcsa_set(self) -> str:
        """The capacity set: ``settings.pcsa_set``."""
        return self.settings.pcsa_set

    def skeleton(self, skeleton: Skeleton) -> Skeleton:
        """The skeleton with this scenario's axis perturbations."""
        for joint, opts in self.axes:
            skeleton = whatif.perturb_axis(skeleton, joint, **opts)  # type: ignore[arg-type]
        return skeleton

    def provenance(self) -> dict[str, object]:
        """The scenario's edits, for a problem's provenance (JSON-ready)."""
        return {
            "scenario": self.label,
            "without": list(self.without),
            "pcsa_scale": dict(self.pcsa_scale),
            "transfers": [t.name for t in self.transfers],
            "transfer_files": [t.path for t in self.transfers],
            "axes": [f"{j}:" + ",".join(f"{k}={v}" for k, v in o.items()) for j, o in self.axes],
        }

    def batch_settings(self) -> dict[str, object]:
        """``{"settings": self.settings}``: the keyword :func:`~fivelink.batch.solve_batch`
        takes (on paths that already carry this scenario's transfers and axis edits). Kept
        for older callers; pass ``settings=scenario.settings``."""
        return {"settings": self.settings}

    def tendons(self, tendons: Sequence[Tendon]) -> tuple[Tendon, ...]:
        """The tendon set with this scenario's transfers."""
        return whatif.apply_transfers(tendons, self.transfers) if self.transfers else tuple(tendons)


def whatif_scenarios(
    tendons: Sequence[Tendon],
    *,
    without: Sequence[str] = (),
    palsy: str | None = None,
    transfers: Sequence[Transfer] = (),
    axes: Sequence[tuple[str, Mapping[str, object]]] = (),
    base: Scenario | None = None,
) -> list[Scenario]:
    """The intact thumb and, for a what-if, the impaired one and the one repaired by
    ``transfers`` (a donor that is one of the model's muscles is no longer paralysed there: it
    now drives the recipient's path).

    Args:
        tendons: The intact tendon set (gives the valid muscle names).
        without: Paralysed muscles.
        palsy: A nerve-palsy preset (:func:`fivelink.io.palsies`), combined with ``without``.
        transfers: Tendon transfers of the repaired thumb.
        axes: Hinge-axis perturbations, (joint, options).
        base: Solve settings (criterion, sigma_max, PCSA set) shared by all scenarios.
    """
    from .io import palsy as load_palsy

    base = base or Scenario()
    names = [t.name for t in tendons]
    for n in without:
        if n not in names:
            raise UnknownName("muscle", n, names)
    removed = tuple(dict.fromkeys(without))
    scale: dict[str, float] = {}
    label = []
    if palsy:
        pal = load_palsy(palsy)
        removed = tuple(dict.fromkeys((*pal.remove, *removed)))
        scale = dict(pal.pcsa_scale)
        label.append(f"{palsy} palsy")
    if without:
        label.append("without " + ",".join(without))
    label += [f"{joint} moved" for joint, _ in axes]
    scale = {m: v for m, v in scale.items() if m not in removed}
    def impaired(removed_muscles, kept_fractions) -> ForceSettings:
        return replace(base.settings, without=tuple(removed_muscles), pcsa_scale=kept_fractions)

    intact = replace(base, label="intact", settings=impaired((), {}), transfers=(), axes=())
    out = [intact]
    if removed or scale or axes:
        out.append(
            replace(
                intact,
                label="; ".join(label),
                settings=impaired(removed, scale),
                axes=tuple(axes),
            )
        )
    if transfers:
        donors = {t.donor for t in transfers if t.donor_is_existing}
        out.append(
            replace(
                intact,
                label=("; ".join(label) + " + " if label else "")
                + " + ".join(t.name for t in transfers),
                settings=impaired((m for m in removed if m not in donors), scale),
                axes=tuple(axes),
                transfers=tuple(transfers),
            )
        )
    return out


# --------------------------------------------------------------------------- outcomes


@fast_init
@dataclass(frozen=True)
class Outcome:
    """One (scenario, posture, load): solved, or why not.

    Attributes:
        scenario: The scenario's label.
        posture: Posture name.
        load_n: Load magnitude [N].
        paths: The compiled model it was solved on.
        solution: Muscle forces and multipliers (None when not ``ok``).
        reactions: CMC, MP and IP reactions (empty when not ``ok``).
        diagnosis: Why no admissible forces balance the load (None when ``ok``).
        failure: A solver that failed on a load that can be balanced (None when ``ok``).
    """

    scenario: str
    posture: str
    load_n: float
    paths: PathModel
    solution: Solution | None = None
    reactions: Mapping[str, JointReaction] = field(default_factory=dict)
    diagnosis: InfeasibleLoad | None = None
    failure: SolverFailed | None = None
    provenance: Mapping[str, object] | None = None  # of the problem, solved or not

    @property
    def ok(self) -> bool:
        """Solved (forces balance the load and passed every check)."""
        return self.solution is not None

    @property
    def name(self) -> str:
        """The posture's name."""
        return self.posture

    def solved(self) -> Solution:
        """The solution; raises the diagnosis (or the solver failure) when there is none."""
        if self.solution is None:
            raise (
                self.diagnosis or self.failure or FivelinkError(f"'{self.posture}' was not solved")
            )
        return self.solution

    @property
    def reason(self) -> str:
        """Why there is no solution ("" when ``ok``)."""
        return "" if self.ok else str(self.diagnosis or self.failure)

    def forces(self) -> dict[str, float]:
        """Force [N] of every muscle of the model (removed ones at 0)."""
        sol = self.solved()
        return {
            n: float(sol.forces[sol.problem.muscles.index(n)]) if n in sol.problem.muscles else 0.0
            for n in self.paths.names
        }

    def raise_for_status(self) -> Outcome:
        """Self when ``ok``; else raise the diagnosis."""
        self.solved()
        return self


#: Kept for the README's name: a solved posture is an ``ok`` outcome.
PostureResult = Outcome


def solve_posture(
    paths: PathModel,
    posture: Posture,
    *,
    scenario: Scenario | None = None,
    load_n: float = 10.0,
    solver: str = SOLVERS[0],
    q: np.ndarray | None = None,
    allow_out_of_range: bool = False,
) -> Outcome:
    """Build, solve and compute the reactions of one posture on compiled ``paths`` (the
    scenario's model edits already applied to them). A load that cannot be balanced gives an
    outcome with ``ok = False``; every other error raises."""
    sc = scenario or _scenario_for()  # the default one, made once (a scenario is frozen)
    if sc.friction > 0 or sc.passive:
        kwargs: dict[str, Any] = {
            "q": q,
            "pcsa_set": sc.pcsa_set,
            "sigma_max": sc.sigma_max,
            "without": sc.without,
            "pcsa_scale": sc.pcsa_scale,
            "allow_out_of_range": allow_out_of_range,
            "criterion": sc.settings.crit,
            "provenance": sc.provenance(),
        }
        return _solve_with_extras(paths, posture, sc, load_n, solver, kwargs)
    if solver == "exact" and sc.settings.crit.quadratic:
        done = _on_kernel(paths, posture, sc, load_n, q, allow_out_of_range)
        if done is not None:
            return done
    kwargs = {
        "q": q,
        "allow_out_of_range": allow_out_of_range,
        "settings": sc.settings,
        "provenance": sc.provenance(),
    }
    problem = build_problem(paths, posture, load_n=load_n, **kwargs)
    unsolved = functools.partial(
        Outcome, sc.label, posture.name, problem.load_n, paths, provenance=dict(problem.provenance)
    )
    return _outcome(problem, solver, unsolved, problem.load_n)


def _on_kernel(paths, posture, sc: Scenario, load_n, q, allow_out_of_range) -> Outcome | None:
    """The exact solve in one call of the compiled kernel (evaluation, QP, bound multipliers,
    reactions and their hinge moments; the kernel's checks: see
    :func:`~fivelink.solvers.kernel_solution`), its record shared read-only by the outcome's
    objects; None when there is no compiled kernel or the kernel did not solve the posture:
    the general path then builds, solves and diagnoses it (a load no forces balance, invalid
    geometry, a near-degenerate QP for the general backends)."""
    fs = sc.settings
    q, load_n, overridden = checked_inputs(paths, posture, q, load_n, fs, check_angles=False)
    solver = _kernel_solver(paths, fs, posture.load, check_range=not allow_out_of_range)
    ans = solver.answer(q, load_n)  # angles not finite or out of range: not SOLVED
    if ans is None or ans.status != SOLVED:
        return None
    v = ans.views
    out = PostureMap(paths.engine.layout, v["outputs"])
    problem = problem_at(
        paths, posture, out, q=q, load_n=load_n, settings=fs, angles_overridden=overridden,
        provenance=sc.provenance(),
    )  # fmt: skip
    keep = problem_columns(paths, fs).keep
    x, mu, nu = v["forces"], v["mu"], v["nu"]
    if keep is not None:
        x, mu, nu = x[keep], mu[keep], nu[keep]
    solution = kernel_solution(
        problem, x, v["lam"], mu, nu,
        solved_status(ans.iterations, float(v["residual"][0])), ans.seconds,
    )  # fmt: skip
    reactions = reactions_from(out, v["rforce"], v["rmoment"] * NM_PER_NMM, v["hinge"])
    return Outcome(
        sc.label, posture.name, load_n, paths, solution, reactions, provenance=problem.provenance
    )


def _kernel_solver(
    paths: PathModel, settings: ForceSettings, load, *, check_range: bool
) -> PostureSolver:
    """The batch kernel's solver of ``paths`` under ``settings`` and ``load``, checking the
    joint ranges or not (the rule of :func:`~fivelink.model.check_q`), made once."""
    cache = paths._kernel_solvers
    key = (settings.key(), id(load), check_range)
    hit = cache.get(key)
    if hit is None or hit[0] is not load:  # the entry holds the load: its id is not reused
        if len(cache) >= 64:
            cache.clear()
        solver = posture_solver(
            paths, load=load, settings=settings, allow_out_of_range=not check_range
        )
        hit = cache[key] = (load, solver)
    return hit[1]


def _solve_with_extras(paths, posture, sc: Scenario, load_n, solver, kwargs) -> Outcome:
    """Friction and passive elements: the load's normal part fixed, its tangential part inside
    the friction cone and the passive moments within their bounds chosen with the muscle forces
    (least squared stress, :func:`~fivelink.capacity.contact.least_stress_extras`), then the
    ordinary solve under that tip force and those moments, so that checks and reactions are the
    usual ones (the passive moments are internal to their joints: not in the reactions)."""
    from .capacity.contact import check_friction, least_stress_extras, problem_with, tip_maps
    from .capacity.passive import passive_bounds
    from .problem import check_load

    mu = check_friction(sc.friction)
    load_n = check_load(load_n)
    base = {k: v for k, v in kwargs.items() if k not in ("criterion", "provenance")}
    maps = tip_maps(paths, posture, **base)
    pb = passive_bounds(maps.problem.q, sc.passive, maps.problem.dof_names)
    unsolved = functools.partial(
        Outcome, sc.label, posture.name, load_n, paths, provenance=dict(maps.problem.provenance)
    )
    try:
        tang, pas = least_stress_extras(maps, load_n, mu, pb.bounds_nmm)
    except InfeasibleLoad as exc:
        return unsolved(diagnosis=exc)
    except SolverFailed as exc:
        return unsolved(failure=exc)
    prov = {**dict(kwargs["provenance"]), "normal_load_N": load_n}
    if mu > 0:
        prov.update(friction=mu, tangential_N=tang.tolist())
    if sc.passive:
        prov.update(
            passive_joints=list(sc.passive),
            passive_bounds_Nmm=pb.bounds_nmm.tolist(),
            passive_outside_measured_span=list(pb.clamped),
        )
    problem = problem_with(paths, posture, maps, load_n, tang, pas,
                           **{**kwargs, "provenance": prov})  # fmt: skip
    return _outcome(problem, solver, unsolved, load_n)


def _outcome(problem, solver: str, unsolved: functools.partial, load_n: float) -> Outcome:
    """Solve ``problem``: the outcome, or ``unsolved`` (an :class:`Outcome` partial with its
    scenario, posture, load and paths) with the diagnosis or the solver failure."""
    label, posture, _, paths = unsolved.args
    try:
        solution = solve(problem, solver)
    except InfeasibleLoad as exc:
        return unsolved(diagnosis=exc)
    except SolverFailed as exc:
        return unsolved(failure=exc)
    reactions = joint_reactions(paths, solution)
    return Outcome(
        label, posture, load_n, paths, solution, reactions, provenance=problem.provenance
    )


def compile_scenario(
    scenario: Scenario, skeleton: Skeleton, tendons: Sequence[Tendon]
) -> PathModel:
    """The compiled model of a scenario (its axis perturbations and transfers applied)."""
    return compile_paths(build_thumb_model(scenario.skeleton(skeleton)), scenario.tendons(tendons))


@dataclass(frozen=True)
class Study:
    """Outcomes of scenarios x postures x loads, in that nesting order."""

    scenarios: tuple[Scenario, ...]
    postures: tuple[str, ...]
    loads: tuple[float, ...]
    outcomes: tuple[Outcome, ...]

    def of(self, scenario: str | int = 0, load_n: float | None = None) -> dict[str, Outcome]:
        """posture -> outcome of one scenario (label or index) at one load (default: first)."""
        label = self.scenarios[scenario].label if isinstance(scenario, int) else scenario
        load = self.loads[0] if load_n is None else load_n
        return {o.posture: o for o in self.outcomes if o.scenario == label and o.load_n == load}


def run(
    skeleton: Skeleton,
    tendons: Sequence[Tendon],
    postures: Sequence[Posture],
    *,
    scenarios: Sequence[Scenario] | None = None,
    loads: Sequence[float] = (10.0,),
    solver: str = SOLVERS[0],
    q: np.ndarray | None = None,
    allow_out_of_range: bool = False,
) -> Study:
    """Every scenario (default: the intact thumb) on every posture at every load [N]; the
    model of each scenario is compiled once (scenarios with the same edits share it)."""
    scenarios = tuple(scenarios or (Scenario(),))
    compiled: dict[tuple, PathModel] = {}
    outcomes = []
    for sc in scenarios:
        key = (
            tuple((j, tuple(sorted(o.items()))) for j, o in sc.axes),
            tuple((t.name, t.path) for t in sc.transfers),
        )
        if key not in compiled:
            compiled[key] = compile_scenario(sc, skeleton, tendons)
        for posture in postures:
            for load in loads:
                outcomes.append(
                    solve_posture(
                        compiled[key],
                        posture,
                        scenario=sc,
                        load_n=load,
                        solver=solver,
                        q=q,
                        allow_out_of_range=allow_out_of_range,
                    )
                )
    return Study(
        scenarios, tuple(p.name for p in postures), tuple(float(x) for x in loads), tuple(outcomes)
    )


# ------------------------------------------------------------- the README's one-posture API


def run_posture(
    pm: PathModel,
    posture: Posture,
    *,
    q: np.ndarray | None = None,
    load_n: float = 10.0,
    solver: str = SOLVERS[0],
    pcsa_set: str = PCSA_SETS[0],
    sigma_max: float | None = None,
    without: Sequence[str] = (),
    pcsa_scale: Mapping[str, float] | None = None,
    allow_out_of_range: bool = False,
    criterion: str = DEFAULT_CRITERION,
) -> Outcome:
    """Solve one posture on ``pm``; raises :class:`InfeasibleLoad` when the load cannot be
    balanced (use :func:`solve_posture` or :func:`run` to get it as an outcome instead)."""
    sc = _scenario_for(without, pcsa_scale, criterion, sigma_max, pcsa_set)
    out = solve_posture(
        pm,
        posture,
        scenario=sc,
        load_n=load_n,
        solver=solver,
        q=q,
        allow_out_of_range=allow_out_of_range,
    )
    return out.raise_for_status()


#: :func:`run_posture`'s options that make its scenario's force settings, in
#: :func:`_scenario_for`'s order.
_RUN_FORCE_OPTIONS = ("without", "pcsa_scale", "criterion", "sigma_max", "pcsa_set")


def _scenario_for(
    without: Sequence[str] = (),
    pcsa_scale: Mapping[str, float] | None = None,
    criterion: str = DEFAULT_CRITERION,
    sigma_max: float | None = None,
    pcsa_set: str = PCSA_SETS[0],
) -> Scenario:
    """The scenario of :func:`run_posture`'s force options, shared by calls with the same
    options (``without`` as a string is left for the settings to refuse)."""
    names = without if isinstance(without, str) else tuple(without)
    options = (names, tuple((pcsa_scale or {}).items()), criterion, sigma_max, pcsa_set)
    try:
        return _scenario_of(*options)
    except TypeError:  # an unhashable option (a criterion object that is not)
        return _scenario_of.__wrapped__(*options)


@functools.lru_cache(maxsize=64, typed=True)
def _scenario_of(without, pcsa_scale, criterion, sigma_max, pcsa_set) -> Scenario:
    """The scenario of :func:`run_posture`'s options (made and validated once per options:
    a scenario is frozen, so calls with the same options share it)."""
    return Scenario(
        label="custom" if (without or pcsa_scale) else "intact",
        without=without,
        pcsa_scale=dict(pcsa_scale),
        criterion=criterion,
        sigma_max=sigma_max,
        pcsa_set=pcsa_set,
    )


def run_report(pm: PathModel, postures: Sequence[Posture], **kwargs) -> dict[str, Outcome]:
    """posture -> outcome on ``pm`` (same options as :func:`run_posture`); a load that cannot
    be balanced is an outcome with ``ok = False`` (with its scenario and provenance), not an
    exception; a solver that fails raises."""
    sc = _scenario_for(**{k: kwargs.pop(k) for k in _RUN_FORCE_OPTIONS if k in kwargs})
    out = {}
    for posture in postures:
        outcome = out[posture.name] = solve_posture(pm, posture, scenario=sc, **kwargs)
        if outcome.failure is not None:
            raise outcome.failure
    return out


__all__ = [
    "Outcome",
    "PostureResult",
    "Scenario",
    "Study",
    "compile_scenario",
    "run",
    "run_posture",
    "run_report",
    "solve_posture",
    "whatif_scenarios",
]
