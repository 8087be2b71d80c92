"""Text tables of solved outcomes, units in the headers: one posture in full, and the paper's
Tables 1-3 side by side for several postures."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..spec import JOINT_NAMES, SURFACE_NAMES
from ..study import Outcome
from ..units import DEG, N_MM
from .export import muscle_table
from .tables import format_table

SURFACE_LABELS = {
    "cmc": "Trapezium (CMC reaction)",
    "mp": "Metacarpal (MP reaction)",
    "ip": "Proximal phalanx (IP reaction)",
}


def _passive_lines(prob) -> list[str]:
    """What the passive joint elements carried, when they were on."""
    prov = prob.provenance
    if "passive_joints" not in prov:
        return []
    n = len(prob.dof_names)
    carried = np.asarray(prov.get("passive_moment_Nmm", [0.0] * n), dtype=float)
    bounds = np.asarray(prov["passive_bounds_Nmm"], dtype=float)
    parts = [
        f"{d} {p:+.1f} (bound {lo:+.1f}..{hi:+.1f})"
        for d, p, (lo, hi) in zip(prob.dof_names, carried, bounds, strict=True)
        if lo or hi
    ]
    outside = [str(j) for j in prov.get("passive_outside_measured_span", [])]  # type: ignore[attr-defined]
    tail = f" (outside the relation's measured span, its edge value: {', '.join(outside)})" if outside else ""
    return ["passive joint moments carried [N·mm]: " + (", ".join(parts) or "none (bounds 0)") + tail]


def format_result(res: Outcome) -> str:
    """Text tables for one solved posture."""
    sol = res.solved()
    prob = sol.problem
    lines = [
        f"posture: {prob.posture}   load: {prob.load_n:g} N   capacity set: {prob.pcsa_set}"
        + (f"   without: {', '.join(prob.removed)}" if prob.removed else ""),
        "angles [deg]: "
        + ", ".join(f"{j}={a / DEG:g}" for j, a in zip(JOINT_NAMES, prob.q, strict=True)),
        *(
            [f"friction {prob.provenance['friction']:g}: normal load "
             f"{prob.provenance['normal_load_N']:g} N, tangential part "
             f"{np.linalg.norm(np.asarray(prob.provenance['tangential_N'], dtype=float)):.2f} N chosen by the optimizer "
             "(least squared stress, inside the friction cone); the load column is the whole tip force"]
            if "friction" in prob.provenance else []
        ),
        *_passive_lines(prob),
        f"solver: {sol.solver} (status '{sol.status}', {sol.solve_time * 1e3:.2f} ms, "
        + (
            f"active set exact after {sol.refine_iterations} iteration(s))"
            if sol.refine_iterations
            else "one kernel call: forces the primal of its multipliers, no refinement)"
        ),
        "",
        f"Muscle forces ({prob.criterion.name}, minimizing: {prob.criterion.description})",
    ]
    rows = [
        [n, f, s, a, "yes" if f > 1e-6 else ("removed" if n in prob.removed else "-")]
        for n, (f, s, a) in muscle_table(res).items()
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
        *(f"warning: {w}" for w in sol.warnings()),
    ]
    return "\n".join(lines)


def format_report(results: Mapping[str, Outcome], load_n: float) -> str:
    """The paper's Tables 1-3 for the solved postures (posture -> outcome), side by side."""
    names = list(results)
    solved = {n: r for n, r in results.items() if r.ok}
    pm = next(iter(results.values())).paths

    def cell(n, fn):
        if n in solved:
            return fn(solved[n])
        return "infeasible" if results[n].diagnosis is not None else "solver failed"

    first = next(iter(solved.values()), None)
    header = f"Load {load_n:g} N" + (
        f"; solver {first.solved().solver}; PCSA set {first.solved().problem.pcsa_set}"
        if first
        else ""
    )
    removed = first.solved().problem.removed if first else ()
    if removed:
        header += f"; without {', '.join(removed)}"
    out = [header, "", f"Table 1  Muscle forces [N] for an applied load of {load_n:g} N"]
    rows = []
    for m in pm.names:
        rows.append([m, *(cell(n, lambda r, m=m: muscle_table(r)[m][0]) for n in names)])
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
    resid = [f"{n} {np.abs(r.solved().residual()).max():.1e}" for n, r in solved.items()]
    out.append("Equilibrium residual max |R f + tau| [N·mm]: " + ", ".join(resid))
    for n, r in solved.items():
        out += [f"warning: {n}: {w}" for w in r.solved().warnings()]
    for n, r in results.items():
        if not r.ok:
            out.append(f"{n}: {r.reason}")
    return "\n".join(out)
