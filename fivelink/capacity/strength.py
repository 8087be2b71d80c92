"""Thumb strength: the largest load in a posture's load direction that muscle forces
0 <= f_i <= S PCSA_i can balance at every hinge (a linear program), the muscles at their cap,
and the solution at that load; and the normative pinch strengths to hold it against."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import InfeasibleLoad, SolverFailed
from ..io.toml import Table, read_toml
from ..paths import PathModel
from ..problem import build_problem
from ..spec import PCSA_SETS, Posture
from ..study import Outcome, Scenario, solve_posture
from ..units import CM2

#: Default maximal muscle stress [N/cm^2]: 0.354 N/mm^2, used for the thumb muscles by Synek,
#: Settles & Stillfried ("Multi-body simulation of a human thumb joint by sliding surfaces",
#: the CMC contact paper fivelink also models), after their ref. [2].
DEFAULT_SIGMA_MAX = 35.4
NORMS_FILE = Path(__file__).resolve().parent.parent / "data" / "pinch_norms.toml"


@dataclass(frozen=True)
class Norm:
    """A normative pinch strength: mean [N] (sd None where the source gives none)."""

    task: str
    test: str
    sex: str
    age_band: str
    mean_n: float
    source: str


def load_norms(path: Path = NORMS_FILE) -> list[Norm]:
    """The shipped normative pinch strengths."""
    root = Table(path, read_toml(path))
    k = root.number("lb_to_N", positive=True)
    return [
        Norm(
            t.str("task"),
            t.str("test"),
            t.str("sex"),
            t.str("age_band"),
            k * t.number("mean_lb", positive=True),
            root.str("source"),
        )
        for t in root.tables("norm")
    ]


@dataclass(frozen=True)
class Strength:
    """The strength of a posture under a stress cap."""

    posture: str
    sigma_max: float  # [N/cm^2]
    strength_n: float  # [N]
    capped: tuple[str, ...]  # muscles at their cap at that load
    outcome: Outcome  # the ordinary solve just below the strength


def max_load(
    paths: PathModel,
    posture: Posture,
    *,
    sigma_max: float = DEFAULT_SIGMA_MAX,
    pcsa_set: str = PCSA_SETS[0],
    without: tuple[str, ...] = (),
    q: np.ndarray | None = None,
) -> Strength:
    """Largest load [N] in the posture's load direction that 0 <= f <= sigma_max PCSA
    balances: max s s.t. R f = s d1 (d1 = the load moments of 1 N), by HiGHS."""
    from scipy.optimize import linprog

    unit = build_problem(
        paths, posture, q=q, load_n=1.0, sigma_max=sigma_max, pcsa_set=pcsa_set, without=without
    )
    sc = unit.scaled()
    m = len(sc.h)
    cost = np.zeros(m + 1)
    cost[-1] = -1.0
    lp = linprog(
        cost,
        A_eq=np.hstack([sc.R, -sc.d[:, None]]),
        b_eq=np.zeros(len(sc.d)),
        bounds=[*((0.0, float(u)) for u in sc.ub), (0.0, None)],
        method="highs",
    )
    if lp.status == 3:
        raise SolverFailed("highs", "the strength is unbounded (no stress cap?)", unit)
    if lp.status != 0:
        raise SolverFailed("highs", f"strength linear program: {lp.message}", unit)
    s = float(lp.x[-1])
    scenario = Scenario(
        label=f"strength, S = {sigma_max:g} N/cm^2",
        without=without,
        sigma_max=sigma_max,
        pcsa_set=pcsa_set,
    )
    out = solve_posture(paths, posture, scenario=scenario, load_n=s * (1 - 1e-9), q=q)
    if not out.ok:  # the LP's optimum is balanceable by construction; anything else is a bug
        raise (
            out.diagnosis or out.failure or InfeasibleLoad(posture.name, s, [], np.zeros(len(sc.d)))
        )
    sol = out.solved()
    cap = sigma_max * sol.problem.pcsa / CM2
    capped = tuple(
        mu
        for mu, f, c in zip(sol.problem.muscles, sol.forces, cap, strict=True)
        if f >= c * (1 - 1e-6)
    )
    return Strength(posture.name, sigma_max, s, capped, out)


def strength_table(
    paths: PathModel, postures: dict[str, Posture], sigma_max: float = DEFAULT_SIGMA_MAX
) -> str:
    """The model's strength against the normative pinch strengths of the same tasks (text)."""
    from ..report.tables import format_table

    norms = load_norms()
    rows = []
    for task in dict.fromkeys(n.task for n in norms):
        if task not in postures:
            continue
        st = max_load(paths, postures[task], sigma_max=sigma_max)
        for n in (x for x in norms if x.task == task):
            rows.append([task, n.test, n.sex, n.mean_n, st.strength_n, st.strength_n / n.mean_n])
    head = (
        f"Strength (muscle stress <= {sigma_max:g} N/cm^2) against normative pinch strength "
        f"({norms[0].source}); measured, not tuned to:"
    )
    return (
        head
        + "\n"
        + format_table(
            ["task", "test", "sex", "norm [N]", "model [N]", "model / norm"], rows, floatfmt=".2f"
        )
    )
