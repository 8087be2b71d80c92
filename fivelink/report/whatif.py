"""What-ifs side by side: per posture, one column per scenario (intact, impaired, repaired)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..study import Outcome, Study
from .tables import format_table


def restoration(intact: Outcome, impaired: Outcome, repaired: Outcome) -> str:
    """How much of the intact balance a transfer restores, by the criterion J:
    (J_impaired - J_repaired) / (J_impaired - J_intact); or the change of feasibility."""
    if not intact.ok:
        return "intact thumb cannot hold it"
    if not repaired.ok:
        return "still unbalanced"
    j0, j2 = intact.solved().objective, repaired.solved().objective
    if not impaired.ok:
        unit = repaired.solved().problem.criterion.unit
        return f"restores balance (impaired: unbalanced); J = {j2:.0f} vs intact {j0:.0f} {unit}"
    j1 = impaired.solved().objective
    if j1 - j0 <= 1e-12 * max(j0, 1.0):
        return "impairment costs nothing here"
    return f"restores {100 * (j1 - j2) / (j1 - j0):.0f} % of the stress cost of the impairment"


def _force_cell(o: Outcome, muscle: str) -> str:
    if not o.ok:
        return "-"
    return f"{o.forces()[muscle]:.1f}" if muscle in o.paths.names else ""


def _criterion_cell(o: Outcome) -> str:
    if not o.ok:
        return "-"
    sol = o.solved()
    crit = sol.problem.criterion
    return f"{crit.name} {sol.objective:.6g} {crit.unit}"


def _unbalanced(o: Outcome) -> str:
    d = o.diagnosis
    if d is None:  # a solver failure, not an unbalanced load
        return o.reason
    return "cannot be balanced; unbalanced hinges " + ", ".join(
        f"{j} ({v:+.1f} N·mm)"
        for j, v in zip(d.dof_names, d.residual_nmm, strict=True)
        if j in d.unbalanced
    )


def format_scenarios(study: Study, load_n: float | None = None) -> str:
    """Per posture: muscle forces [N], joint forces |F| [N] and the criterion's value, one
    column per scenario; an unbalanced posture shows which hinges cannot be balanced, and a
    muscle asked for more than its maximal force is a warning under the table."""
    load = study.loads[0] if load_n is None else load_n
    labels = [s.label for s in study.scenarios]
    columns: Sequence[dict[str, Outcome]] = [study.of(lab, load) for lab in labels]
    out = [f"What-if, {load:g} N load. Columns: " + " | ".join(labels)]
    for posture in study.postures:
        out += ["", f"{posture}"]
        cols = [c[posture] for c in columns]
        names: list[str] = []
        for o in cols:
            names += [n for n in o.paths.names if n not in names]
        rows = []
        for m in names:
            rows.append([m] + [_force_cell(o, m) for o in cols])
        for surf, label in (("cmc", "|F| CMC [N]"), ("mp", "|F| MP [N]"), ("ip", "|F| IP [N]")):
            rows.append(
                [label]
                + [f"{np.linalg.norm(o.reactions[surf].force):.1f}" if o.ok else "-" for o in cols]
            )
        crits = {(c.name, c.unit) for c in (o.solved().problem.criterion for o in cols if o.ok)}
        if len(crits) == 1:  # one criterion: its name and unit label the row
            name, unit = crits.pop()
            rows.append(
                [f"{name} [{unit}]"] + [f"{o.solved().objective:.6g}" if o.ok else "-" for o in cols]
            )
        elif crits:  # scenarios under different criteria: each cell says its own
            rows.append(["criterion"] + [_criterion_cell(o) for o in cols])
        out.append(format_table(["muscle force [N]", *labels], rows))
        for lab, o in zip(labels, cols, strict=True):
            if not o.ok:
                out.append(f"  {lab}: {_unbalanced(o)}")
            else:  # a muscle asked for more than it can develop: said in the table's place
                out += [f"  warning: {lab}: {w}" for w in o.solved().warnings()]
        if len(cols) >= 3:
            out.append(f"  {labels[2]}: {restoration(cols[0], cols[1], cols[2])}")
    return "\n".join(out)
