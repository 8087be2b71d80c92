"""Machine-readable results: the JSON document of ``fivelink solve --json`` (stable keys, the
provenance of every input) and a long-format CSV."""

from __future__ import annotations

import io as _io

import numpy as np

from ..spec import JOINT_NAMES
from ..study import Outcome, Study
from ..units import CM2, DEG, MM, N_MM
from ..version import __version__


def muscle_table(outcome: Outcome) -> dict[str, tuple[float, float, float]]:
    """(force [N], stress [N/cm^2], PCSA [cm^2]) of every muscle of the outcome's model,
    removed ones at zero."""
    sol = outcome.solved()
    out = {}
    for name, tendon in zip(outcome.paths.names, outcome.paths.tendons, strict=True):
        pcsa = tendon.pcsa[sol.problem.pcsa_set] / CM2
        if name in sol.problem.muscles:
            i = sol.problem.muscles.index(name)
            pcsa = float(sol.problem.pcsa[i] / CM2)  # as used (a palsy may have scaled it)
            out[name] = (float(sol.forces[i]), float(sol.stress[i]), pcsa)
        else:
            out[name] = (0.0, 0.0, pcsa)
    return out


def result_to_dict(outcome: Outcome) -> dict:
    """The JSON document of ``fivelink solve --json`` (keys are stable)."""
    sol = outcome.solved()
    prob = sol.problem
    arms = {}
    for name in outcome.paths.names:
        if name in prob.muscles:
            col = prob.R[:, prob.muscles.index(name)]
            arms[name] = {j: float(col[k] / MM) for k, j in enumerate(prob.dof_names)}
    return {
        "ok": True,
        "posture": prob.posture,
        "load_N": prob.load_n,
        "angles_deg": {
            j: round(float(a / DEG), 9) for j, a in zip(JOINT_NAMES, prob.q, strict=True)
        },
        "solver": sol.solver,
        "status": sol.status,
        "solve_time_s": sol.solve_time,
        "pcsa_set": prob.pcsa_set,
        "criterion": prob.criterion.name,
        "scenario": outcome.scenario,
        "provenance": {
            **dict(prob.provenance),
            "solver": sol.solver,
            "fivelink_version": __version__,
        },
        "dofs": list(prob.dof_names),
        "without": list(prob.removed),
        "objective": {"value": sol.objective, "unit": prob.criterion.unit},
        "warnings": sol.warnings(),
        "objective_N2_per_cm4": sol.objective,
        "muscles": {
            name: {
                "force_N": f,
                "stress_N_per_cm2": s,
                "pcsa_cm2": a,
                "active": bool(f > 1e-6),
                "removed": name in prob.removed,
            }
            for name, (f, s, a) in muscle_table(outcome).items()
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
            for name, r in outcome.reactions.items()
        },
    }


def outcome_to_dict(outcome: Outcome) -> dict:
    """``result_to_dict`` of a solved outcome; for one without a solution, why not."""
    if outcome.ok:
        return result_to_dict(outcome)
    d = outcome.diagnosis
    return {
        "ok": False,
        "posture": outcome.posture,
        "load_N": outcome.load_n,
        "scenario": outcome.scenario,
        "unbalanced": list(d.unbalanced) if d is not None else [],
        "residual_Nmm": (
            {j: float(r) for j, r in zip(d.dof_names, d.residual_nmm, strict=True)} if d else {}
        ),
        "error": outcome.reason,
        "provenance": dict(outcome.provenance or {}),
    }


def study_to_dict(study: Study) -> dict:
    """Every scenario, posture and load of a study (``report --json``, what-if ``solve --json``)."""
    return {
        "ok": all(o.ok for o in study.outcomes),
        "loads_N": list(study.loads),
        "postures": list(study.postures),
        "scenarios": [
            {
                "label": sc.label,
                "outcomes": [outcome_to_dict(o) for o in study.outcomes if o.scenario == sc.label],
            }
            for sc in study.scenarios
        ],
    }


def study_to_csv(study: Study) -> str:
    """Long-format CSV of a study: scenario, posture, load, then the columns of ``result_to_csv``."""
    import csv  # only the CSV output needs it

    buf = _io.StringIO()
    w = csv.writer(buf)
    w.writerow(["scenario", "posture", "load_N", "section", "name", "quantity", "value", "unit"])
    for o in study.outcomes:
        if not o.ok:
            w.writerow([o.scenario, o.posture, o.load_n, "error", "", "reason", o.reason, ""])
            continue
        rows = list(csv.reader(_io.StringIO(result_to_csv(o))))[1:]
        for r in rows:
            w.writerow([o.scenario, o.posture, o.load_n, *r])
    return buf.getvalue()


def result_to_csv(outcome: Outcome) -> str:
    """Long-format CSV: section, name, quantity, value, unit (provenance rows first)."""
    import csv

    doc = result_to_dict(outcome)
    buf = _io.StringIO()
    w = csv.writer(buf)
    w.writerow(["section", "name", "quantity", "value", "unit"])
    for key, value in doc["provenance"].items():
        text = ";".join(map(str, value)) if isinstance(value, list) else value
        w.writerow(["provenance", key, "", "" if text is None else text, ""])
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
