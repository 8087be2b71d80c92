"""Run a posture end to end (moment arms, solve, reactions) and present the results: text
tables with units in the headers (the layout of the paper's Tables 1-3), JSON and CSV."""

from __future__ import annotations

import csv
import io as _io
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .exceptions import InfeasibleLoad
from .paths import PathModel
from .problem import build_problem
from .reactions import JointReaction, joint_reactions
from .solution import Solution
from .solvers import SOLVERS, solve
from .spec import JOINT_NAMES, SURFACE_NAMES, Posture
from .tables import format_table
from .units import CM2, DEG, MM, N_MM

SURFACE_LABELS = {
    "cmc": "Trapezium (CMC reaction)",
    "mp": "Metacarpal (MP reaction)",
    "ip": "Proximal phalanx (IP reaction)",
}


@dataclass(frozen=True)
class PostureResult:
    """A solved posture: the solution and the joint reactions."""

    solution: Solution
    reactions: dict[str, JointReaction]

    @property
    def name(self) -> str:
        return self.solution.problem.posture


def run_posture(
    pm: PathModel,
    posture: Posture,
    *,
    q: np.ndarray | None = None,
    load_n: float = 10.0,
    solver: str = SOLVERS[0],
    pcsa_set: str | None = None,
    sigma_max: float | None = None,
    without: Sequence[str] = (),
    pcsa_scale=None,
    allow_out_of_range: bool = False,
) -> PostureResult:
    """Build, solve and compute the reactions of one posture."""
    kwargs = {} if pcsa_set is None else {"pcsa_set": pcsa_set}
    problem = build_problem(
        pm,
        posture,
        q=q,
        load_n=load_n,
        sigma_max=sigma_max,
        without=without,
        pcsa_scale=pcsa_scale,
        allow_out_of_range=allow_out_of_range,
        **kwargs,
    )
    solution = solve(problem, solver)
    return PostureResult(solution, joint_reactions(pm, solution))


def muscle_table(pm: PathModel, sol: Solution) -> dict[str, tuple[float, float, float]]:
    """(force [N], stress [N/cm^2], PCSA [cm^2]) for every muscle, removed ones at zero."""
    out = {}
    for name, tendon in zip(pm.names, pm.tendons, strict=True):
        pcsa = tendon.pcsa[sol.problem.pcsa_set] / CM2
        if name in sol.problem.muscles:
            i = sol.problem.muscles.index(name)
            out[name] = (float(sol.forces[i]), float(sol.stress[i]), pcsa)
        else:
            out[name] = (0.0, 0.0, pcsa)
    return out


def result_to_dict(pm: PathModel, res: PostureResult) -> dict:
    """The JSON document of ``fivelink solve --json`` (keys are stable)."""
    sol, prob = res.solution, res.solution.problem
    muscles = muscle_table(pm, sol)
    arms = {}
    for name in pm.names:
        if name in prob.muscles:
            col = prob.R[:, prob.muscles.index(name)]
            arms[name] = {j: float(col[k] / MM) for k, j in enumerate(prob.dof_names)}
    return {
        "posture": prob.posture,
        "load_N": prob.load_n,
        "angles_deg": {
            j: round(float(a / DEG), 9) for j, a in zip(JOINT_NAMES, prob.q, strict=True)
        },
        "solver": sol.solver,
        "status": sol.status,
        "solve_time_s": sol.solve_time,
        "pcsa_set": prob.pcsa_set,
        "dofs": list(prob.dof_names),
        "without": list(prob.removed),
        "objective_N2_per_cm4": sol.objective,
        "muscles": {
            name: {
                "force_N": f,
                "stress_N_per_cm2": s,
                "pcsa_cm2": a,
                "active": bool(f > 1e-6),
                "removed": name in prob.removed,
            }
            for name, (f, s, a) in muscles.items()
        },
        "moment_arms_mm": arms,
        "load_moments_Nmm": {
            j: float(t / N_MM) for j, t in zip(prob.dof_names, prob.tau, strict=True)
        },
        "residual_Nmm": {j: float(r) for j, r in zip(prob.dof_names, sol.residual(), strict=True)},
        "reactions": {
            name: {
                "force_N": r.force.tolist(),
                "moment_Nmm": (r.moment / N_MM).tolist(),
                "frame": "trapezium",
                "centre_mm": (r.centre / MM).tolist(),
                "joint_frame_axes": r.frame.T.tolist(),
                "force_joint_frame_N": r.force_joint.tolist(),
                "moment_joint_frame_Nmm": (r.moment_joint / N_MM).tolist(),
                "magnitude_N": float(np.linalg.norm(r.force)),
                "moment_magnitude_Nmm": float(np.linalg.norm(r.moment) / N_MM),
                "compression_N": r.compression,
                "shear_N": r.shear,
            }
            for name, r in res.reactions.items()
        },
    }


def format_result(pm: PathModel, res: PostureResult) -> str:
    """Text tables for one solved posture."""
    sol, prob = res.solution, res.solution.problem
    lines = [
        f"posture: {prob.posture}   load: {prob.load_n:g} N   PCSA set: {prob.pcsa_set}"
        + (f"   without: {', '.join(prob.removed)}" if prob.removed else ""),
        "angles [deg]: "
        + ", ".join(f"{j}={a / DEG:g}" for j, a in zip(JOINT_NAMES, prob.q, strict=True)),
        f"solver: {sol.solver} (status '{sol.status}', {sol.solve_time * 1e3:.2f} ms, "
        f"active set exact after {sol.refine_iterations} iteration(s))",
        "",
        "Muscle forces (minimum sum of squared stress)",
    ]
    rows = [
        [n, f, s, a, "yes" if f > 1e-6 else ("removed" if n in prob.removed else "-")]
        for n, (f, s, a) in muscle_table(pm, sol).items()
    ]
    lines.append(
        format_table(["muscle", "force [N]", "stress [N/cm^2]", "PCSA [cm^2]", "active"], rows)
    )
    lines += [
        "",
        "Joint reactions: force and moment of the proximal bone's distal surface on the distal part",
    ]
    rows = []
    for name in SURFACE_NAMES:
        r = res.reactions[name]
        rows.append(
            [
                SURFACE_LABELS[name],
                float(np.linalg.norm(r.force)),
                r.compression,
                r.shear,
                float(np.linalg.norm(r.moment) / N_MM),
                " ".join(f"{v:7.1f}" for v in r.force),
                " ".join(f"{v:8.1f}" for v in r.moment / N_MM),
            ]
        )
    lines.append(
        format_table(
            [
                "distal surface of",
                "|F| [N]",
                "compression [N]",
                "shear [N]",
                "|M| [N·mm]",
                "F x y z [N] (trapezium frame)",
                "M x y z [N·mm]",
            ],
            rows,
            floatfmt=".1f",
        )
    )
    resid = np.abs(sol.residual()).max()
    lines += [
        "",
        f"equilibrium residual max |R f + tau| = {resid:.2e} N·mm over the {len(prob.dof_names)} equilibrium axes",
    ]
    return "\n".join(lines)


def result_to_csv(pm: PathModel, res: PostureResult) -> str:
    """Long-format CSV: section, name, quantity, value, unit."""
    doc = result_to_dict(pm, res)
    buf = _io.StringIO()
    w = csv.writer(buf)
    w.writerow(["section", "name", "quantity", "value", "unit"])
    for name, m in doc["muscles"].items():
        w.writerow(["muscle", name, "force", m["force_N"], "N"])
        w.writerow(["muscle", name, "stress", m["stress_N_per_cm2"], "N/cm^2"])
        w.writerow(["muscle", name, "pcsa", m["pcsa_cm2"], "cm^2"])
    for name, r in doc["reactions"].items():
        for axis, v in zip("xyz", r["force_N"], strict=True):
            w.writerow(["reaction", name, f"force_{axis}", v, "N"])
        for axis, v in zip("xyz", r["moment_Nmm"], strict=True):
            w.writerow(["reaction", name, f"moment_{axis}", v, "N·mm"])
        w.writerow(["reaction", name, "compression", r["compression_N"], "N"])
        w.writerow(["reaction", name, "shear", r["shear_N"], "N"])
    for j, v in doc["residual_Nmm"].items():
        w.writerow(["residual", j, "moment", v, "N·mm"])
    return buf.getvalue()


def run_report(
    pm: PathModel, postures: Sequence[Posture], **kwargs
) -> dict[str, PostureResult | InfeasibleLoad]:
    """Every posture solved; an infeasible one is kept as its error, not raised."""
    out: dict[str, PostureResult | InfeasibleLoad] = {}
    for posture in postures:
        try:
            out[posture.name] = run_posture(pm, posture, **kwargs)
        except InfeasibleLoad as exc:
            out[posture.name] = exc
    return out


def format_report(
    pm: PathModel, results: dict[str, PostureResult | InfeasibleLoad], load_n: float
) -> str:
    """The paper's Tables 1-3 for the solved postures, side by side."""
    names = list(results)
    solved = {n: r for n, r in results.items() if isinstance(r, PostureResult)}

    def cell(n, fn):
        return fn(solved[n]) if n in solved else "infeasible"

    first = next(iter(solved.values()), None)
    header = f"Load {load_n:g} N" + (
        f"; solver {first.solution.solver}; PCSA set {first.solution.problem.pcsa_set}"
        if first
        else ""
    )
    removed = first.solution.problem.removed if first else ()
    if removed:
        header += f"; without {', '.join(removed)}"
    out = [header, "", f"Table 1  Muscle forces [N] for an applied load of {load_n:g} N"]
    rows = []
    for m in pm.names:
        rows.append(
            [m, *(cell(n, lambda r, m=m: muscle_table(pm, r.solution)[m][0]) for n in names)]
        )
    out.append(format_table(["muscle", *(f"{n} [N]" for n in names)], rows, floatfmt=".1f"))
    out += [
        "",
        f"Table 2  Joint force |F| [N] (compression / shear [N]) for an applied load of {load_n:g} N",
    ]
    rows = []
    for s in SURFACE_NAMES:
        rows.append(
            [
                SURFACE_LABELS[s],
                *(
                    cell(
                        n,
                        lambda r, s=s: (
                            f"{np.linalg.norm(r.reactions[s].force):.1f} ({r.reactions[s].compression:.1f} / {r.reactions[s].shear:.1f})"
                        ),
                    )
                    for n in names
                ),
            ]
        )
    out.append(format_table(["distal surface of", *(f"{n} [N]" for n in names)], rows))
    out += [
        "",
        f"Table 3  Joint moment |M| [N·mm] about the surface centre for an applied load of {load_n:g} N",
    ]
    rows = [
        [
            SURFACE_LABELS[s],
            *(
                cell(n, lambda r, s=s: float(np.linalg.norm(r.reactions[s].moment) / N_MM))
                for n in names
            ),
        ]
        for s in SURFACE_NAMES
    ]
    out.append(
        format_table(["distal surface of", *(f"{n} [N·mm]" for n in names)], rows, floatfmt=".1f")
    )
    ratio = (
        [f"{n} {np.linalg.norm(r.reactions['cmc'].force) / load_n:.1f}x" for n, r in solved.items()]
        if load_n > 0
        else []
    )
    if ratio:
        out += ["", "Trapezium force / load: " + ", ".join(ratio)]
    resid = [f"{n} {np.abs(r.solution.residual()).max():.1e}" for n, r in solved.items()]
    out.append("Equilibrium residual max |R f + tau| [N·mm]: " + ", ".join(resid))
    for n, r in results.items():
        if isinstance(r, InfeasibleLoad):
            out.append(f"{n}: {r}")
    return "\n".join(out)
