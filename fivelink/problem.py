r"""The static optimization problem, separate from its solve.

For a posture q and a load: muscle forces :math:`f \ge 0` [N] minimize a criterion
(:mod:`fivelink.criteria`; default the paper's :math:`\sum_i (f_i / A_i)^2`, A = PCSA) subject
to :math:`R(q) f + \tau(q) = 0`, the moment equilibrium about the equilibrium DOFs (the five
hinge axes: the paper's eq. 5), optionally with :math:`f_i \le \sigma_{max} A_i`. A
:class:`StressProblem` holds SI data and its provenance; ``scaled()`` gives the QP
``min sum h_i x_i^2`` in mm, N and N·mm, the general form every backend takes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple, SupportsFloat

import numpy as np

from .criteria import Criterion, SquaredStress, objective
from .exceptions import InvalidValue
from .forces import (
    SETTINGS_CACHED,
    ForceModel,
    ForceSettings,
    ScaledQP,
    check_pcsa_scale,
    check_weights,
    settings_of,
)
from .kernel.posture_map import PostureMap, scaled_equilibrium
from .model import check_q
from .paths import PathModel, check_margins, node_forces
from .records import fast_init
from .spec import JOINT_NAMES, Posture
from .statics import AppliedLoad
from .units import CM2, DEG, MM, N_MM


@fast_init
@dataclass(frozen=True)
class StressProblem:
    """Everything a backend needs, and what the report needs to explain it.

    Attributes:
        muscles: Names of the muscles that may carry force (columns of ``R``).
        R: Moment arms (5, m) [m].
        tau: Load moments about the hinges (5,) [N·m].
        pcsa: (m,) [m^2].
        upper: Upper force bounds (m,) [N]; inf = none.
        q: Posture [rad].
        posture: Posture name.
        load_n: Load magnitude [N].
        applied: The load placed in the world.
        pcsa_set: Which PCSA set.
        removed: Muscles excluded (paralysed); they carry no force.
        lengths: Tendon lengths (m,) [m].
        dof_names: The equilibrium DOFs (rows of ``R`` and ``tau``).
        criterion: What the forces minimize (:mod:`fivelink.criteria`).
        provenance: Where every input came from: model name and file, tendon set, PCSA set,
            posture and its file, load, criterion, scenario (JSON-ready strings and numbers).
        posture_map: The kernel's outputs at ``q`` with this load's geometry (SI, named
            fields): the reaction maps come from it.
    """

    muscles: tuple[str, ...]
    R: np.ndarray
    tau: np.ndarray
    pcsa: np.ndarray
    upper: np.ndarray
    q: np.ndarray
    posture: str
    load_n: float
    applied: AppliedLoad
    pcsa_set: str
    removed: tuple[str, ...] = ()
    lengths: np.ndarray | None = None
    dof_names: tuple[str, ...] = JOINT_NAMES
    criterion: Criterion = field(default_factory=SquaredStress)
    provenance: Mapping[str, object] = field(default_factory=dict)
    posture_map: PostureMap | None = field(default=None, repr=False, compare=False)

    def scaled(self) -> ScaledQP:
        """The problem in the backends' units (mm, N, N·mm) with the criterion's weights
        (made once per problem; its arrays are read-only)."""
        return self._scaled

    @cached_property
    def _scaled(self) -> ScaledQP:
        eq = scaled_equilibrium(self.R, self.tau)
        qp = ScaledQP(
            R=eq.R,
            d=eq.d,
            h=self.criterion.weights(self.pcsa / CM2),
            ub=self.upper.copy(),
        )
        for a in (qp.R, qp.d, qp.h, qp.ub):
            a.flags.writeable = False
        return qp

    def objective(self, forces: np.ndarray) -> float:
        """The criterion's value at ``forces`` [N], in ``criterion.unit``."""
        return objective(self.criterion, forces, self.pcsa / CM2)

    def residual(self, forces: np.ndarray) -> np.ndarray:
        """Equilibrium residual R f + tau per hinge [N·mm]."""
        eq = scaled_equilibrium(self.R, self.tau)
        return eq.R @ forces - eq.d

    def to_dict(self) -> dict:
        """A JSON-ready description (mm, N, N·mm, cm^2, deg)."""
        return {
            "posture": self.posture,
            "load_N": self.load_n,
            "angles_deg": {j: float(a / DEG) for j, a in zip(JOINT_NAMES, self.q, strict=True)},
            "criterion": self.criterion.name,
            "provenance": dict(self.provenance),
            "muscles": list(self.muscles),
            "removed": list(self.removed),
            "pcsa_set": self.pcsa_set,
            "pcsa_cm2": (self.pcsa / CM2).tolist(),
            "upper_N": [None if not np.isfinite(u) else float(u) for u in self.upper],
            "dofs": list(self.dof_names),
            "moment_arms_mm": (self.R / MM).tolist(),
            "load_moments_Nmm": (self.tau / N_MM).tolist(),
        }

    def save(self, path) -> None:
        """Write ``to_dict()`` as JSON (atomically)."""
        from .atomic import write_text

        write_text(path, json.dumps(self.to_dict(), indent=2))


#: Largest load accepted [N]: adult key-pinch strength is of the order of 60-120 N
#: (Mathiowetz et al. 1985, Arch Phys Med Rehabil 66:69); 100 times that is no thumb load.
MAX_LOAD_N = 10_000.0


def check_load(load_n: SupportsFloat | str) -> float:
    """A load magnitude [N] must be finite, non-negative and at most ``MAX_LOAD_N``."""
    try:
        value = float(load_n)
    except (TypeError, ValueError):
        raise InvalidValue(f"load must be a number of newtons, got {load_n!r}") from None
    if not math.isfinite(value) or value < 0:
        raise InvalidValue(f"load must be a finite, non-negative number of newtons, got {load_n}")
    if value > MAX_LOAD_N:
        raise InvalidValue(
            f"load {value:.10g} N exceeds {MAX_LOAD_N:g} N, 100 times adult pinch strength "
            "(60-120 N, Mathiowetz 1985): not a thumb load"
        )
    return value


def build_problem(
    pm: PathModel,
    posture: Posture,
    *,
    q: np.ndarray | None = None,
    load_n: float = 10.0,
    pcsa_set: str | None = None,
    sigma_max: float | None = None,
    without: Sequence[str] | None = None,
    pcsa_scale: Mapping[str, float] | None = None,
    allow_out_of_range: bool = False,
    criterion: str | Criterion | None = None,
    provenance: Mapping[str, object] | None = None,
    settings: ForceSettings | None = None,
) -> StressProblem:
    """Build the stress-minimization problem at a posture.

    Args:
        pm: Compiled tendon paths.
        posture: Gives the load (point, direction) and, unless ``q`` is given, the angles.
        q: Angles [rad] overriding the posture's.
        load_n: Load magnitude [N].
        settings: How the forces are found (:class:`~fivelink.forces.ForceSettings`); or
            the separate options below (not both):
        pcsa_set: The capacity set, one of ``PCSA_SETS`` (default the first; its PCSA weights
            the criterion).
        sigma_max: Optional maximum muscle stress [N/cm^2]: f_i <= sigma_max * PCSA_i.
        without: Muscles that produce no force.
        pcsa_scale: Muscle -> kept fraction of its PCSA (a partly paralysed unit, e.g. FPB
            with one head lost: 0.5).
        criterion: A name in ``fivelink.criteria.CRITERIA`` or a criterion object (default
            squared stress).
        allow_out_of_range: Accept angles outside the joint ranges.
        provenance: Extra provenance (e.g. the scenario); the model, tendons, PCSA set,
            posture and load are recorded here.
    """
    fs = settings_of(
        settings,
        pcsa_set=pcsa_set,
        criterion=criterion,
        sigma_max=sigma_max,
        without=without,
        pcsa_scale=pcsa_scale,
    )
    q, load_n, overridden = checked_inputs(
        pm, posture, q, load_n, fs, allow_out_of_range=allow_out_of_range
    )
    out = pm.engine.evaluate(q, pm._packed(posture.load))
    check_margins(pm, out.margins, q)
    return problem_at(
        pm, posture, out, q=q, load_n=load_n, settings=fs, angles_overridden=overridden,
        provenance=provenance,
    )  # fmt: skip


def checked_inputs(
    pm: PathModel,
    posture: Posture,
    q: np.ndarray | None,
    load_n: SupportsFloat,
    settings: ForceSettings,
    *,
    allow_out_of_range: bool = False,
    check_angles: bool = True,
) -> tuple[np.ndarray, float, bool]:
    """(angles [rad], load [N], whether ``q`` overrides the posture's angles) of a problem at
    ``posture``, each checked, in this order: a posture without a load, a load out of range,
    a muscle of ``settings`` the model does not have, angles not finite or out of range
    (unless not ``check_angles``: the caller's kernel checks them by the same rule)."""
    if posture.load is None:
        raise InvalidValue(f"posture '{posture.name}' has no [load] table")
    load = check_load(load_n)
    ForceModel.of(pm, settings)  # names the model's muscles when settings name another
    if q is None:
        return posture.q_readonly, load, False
    angles = np.array(q, dtype=float)  # the problem's own (the caller may change theirs)
    if angles.shape != posture.q_readonly.shape:
        n = len(posture.q_values)
        raise InvalidValue(f"expected {n} joint angles, shape ({n},) [rad], got shape {angles.shape}")
    angles.flags.writeable = False
    # the posture's own values (NaN never equal), as np.array_equal says, in a tenth its time
    overridden = tuple(angles.tolist()) != posture.q_values
    if check_angles:
        check_q(pm.thumb.skeleton, angles, allow_out_of_range=allow_out_of_range)
    return angles, load, overridden


def problem_at(
    pm: PathModel,
    posture: Posture,
    out: PostureMap,
    *,
    q: np.ndarray,
    load_n: float,
    settings: ForceSettings,
    angles_overridden: bool = False,
    provenance: Mapping[str, object] | None = None,
) -> StressProblem:
    """The problem at ``posture`` from the kernel's outputs ``out`` at angles ``q`` [rad]
    (evaluated with the posture's load, its geometry checked) under load_n [N] (checked):
    what :func:`build_problem` returns after its checks and evaluation."""
    fs = settings
    cols = problem_columns(pm, fs)
    keep = cols.keep
    # a read-only posture map is the problem's own (the kernel's record of this call): its
    # views are the problem's arrays; a writeable one is copied from
    private = not out.vector.flags.writeable
    arms = out.arms_by_dof  # (n_dof, m) [m]
    if keep is not None:
        arms = arms[:, keep]
    lengths = out.lengths if keep is None else out.lengths[keep]
    return StressProblem(
        muscles=cols.muscles,
        R=arms if private or keep is not None else arms.copy(),
        tau=load_n * out.tau_per_n,
        pcsa=cols.pcsa,
        upper=cols.upper,
        q=q,
        posture=posture.name,
        load_n=load_n,
        applied=AppliedLoad(
            body=out.layout.load_body,
            point=out.load_point if private else out.load_point.copy(),
            force=load_n * out.load_direction,
        ),
        pcsa_set=fs.pcsa_set,
        removed=cols.removed,
        lengths=lengths if private or keep is not None else lengths.copy(),
        dof_names=pm.thumb.dof_names,
        criterion=fs.crit,
        posture_map=out,
        provenance={
            **paths_provenance(pm),
            "posture": posture.name,
            "posture_file": posture.path,
            "angles_overridden": bool(angles_overridden),
            "load_N": load_n,
            "pcsa_set": fs.pcsa_set,
            "criterion": fs.crit.name,
            "sigma_max_N_per_cm2": fs.sigma_max,
            "without": list(fs.without),
            "pcsa_scale": dict(fs.pcsa_scale),
            **dict(provenance or {}),
        },
    )


class ProblemColumns(NamedTuple):
    """The problem's columns under one force setting: the muscles that may carry force, the
    removed ones, the mask of the first among the model's (None: all of them), their PCSA
    [m^2] and upper bounds [N] (read-only: shared by every problem of these settings)."""

    muscles: tuple[str, ...]
    removed: tuple[str, ...]
    keep: np.ndarray | None
    pcsa: np.ndarray
    upper: np.ndarray


def problem_columns(pm: PathModel, settings: ForceSettings) -> ProblemColumns:
    """:class:`ProblemColumns` of ``pm`` under ``settings``, made once per model and settings."""
    cache = pm._problem_columns
    key = settings.key()
    hit = cache.get(key)
    if hit is None:
        forces = ForceModel.of(pm, settings)
        keep = forces.keep
        if len(cache) >= SETTINGS_CACHED:  # a sweep over many settings: start again
            cache.clear()
        hit = cache[key] = ProblemColumns(
            tuple(n for n, k in zip(pm.names, keep.tolist(), strict=True) if k),
            tuple(n for n, k in zip(pm.names, keep.tolist(), strict=True) if not k),
            None if keep.all() else keep,
            forces.pcsa[keep],
            forces.ub[keep],
        )
        for a in (hit.pcsa, hit.upper):
            a.flags.writeable = False
    return hit


def paths_provenance(pm: PathModel) -> dict[str, object]:
    """Where a compiled model came from: skeleton name, file and MP order, tendon files (a
    new dict with new lists: the caller may extend them)."""
    base = pm._provenance
    return {**base, "tendons": list(base["tendons"]), "tendon_files": list(base["tendon_files"])}


def tendon_node_forces(pm: PathModel, problem: StressProblem, forces: np.ndarray, placements=None):
    """(body, point, force) triples [m, N] of every tendon node at the solution
    (``placements`` from ``body_placements`` may be passed to reuse a kinematics pass)."""
    per_tendon = node_forces(pm, problem.q, placements)
    out = []
    for name, tension in zip(problem.muscles, forces, strict=True):
        nf = per_tendon[pm.names.index(name)]
        for k, p, f in zip(nf.body, nf.points, nf.forces, strict=True):
            out.append((int(k), p, tension * f))
    return out


__all__ = [
    "ForceSettings",
    "ScaledQP",
    "StressProblem",
    "build_problem",
    "check_load",
    "check_pcsa_scale",
    "check_weights",
    "paths_provenance",
    "tendon_node_forces",
]
