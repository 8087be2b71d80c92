"""Golden values: the numbers the README and ``fivelink report`` / ``compare-paper`` print,
and the carpus model's static ones, pinned so that a refactor that changes one fails loudly (``tests/test_golden.py``).

Regenerating is a deliberate act, after a change whose effect on the numbers is understood and
written down: ``make golden`` (= ``python -m tests.golden --write``).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import fivelink as fl
from fivelink.io import load_transfer
from fivelink.units import N_MM

GOLDEN_FILE = Path(__file__).resolve().parent / "reference" / "golden.json"
LOAD_N = 10.0
#: Tolerances of the comparison: forces [N], moments [N·mm], ratios [-].
TOL = {"force_N": 1e-6, "moment_Nmm": 1e-5, "ratio": 1e-7}


def _outcome_values(o: fl.Outcome) -> dict:
    if not o.ok:
        return {"ok": False, "unbalanced": list(o.diagnosis.unbalanced)}
    rx = o.reactions
    return {
        "ok": True,
        "forces_N": o.forces(),
        "reaction_force_N": {s: float(np.linalg.norm(r.force)) for s, r in rx.items()},
        "compression_N": {s: r.compression for s, r in rx.items()},
        "shear_N": {s: r.shear for s, r in rx.items()},
        "reaction_moment_Nmm": {s: float(np.linalg.norm(r.moment) / N_MM) for s, r in rx.items()},
        "cmc_force_over_load": float(np.linalg.norm(rx["cmc"].force) / o.load_n),
    }


def compute() -> dict:
    """The golden values from the current code and data."""
    tendons = fl.load_tendons()
    out: dict = {"load_N": LOAD_N, "cases": {}}
    cases = {
        "default": (fl.load_skeleton(), [fl.Scenario()]),
        "spherical-cmc": (fl.load_skeleton("spherical-cmc"), [fl.Scenario()]),
        "low-median+opponensplasty": (
            fl.load_skeleton(),
            fl.whatif_scenarios(
                tendons,
                palsy="low-median",
                transfers=[load_transfer("opponensplasty-fds4", tendons)],
            ),
        ),
    }
    for case, (skeleton, scenarios) in cases.items():
        postures = [fl.load_posture(n, skeleton=skeleton) for n in fl.available("postures")]
        study = fl.run(skeleton, tendons, postures, scenarios=scenarios, loads=(LOAD_N,))
        out["cases"][case] = {
            sc.label: {p: _outcome_values(o) for p, o in study.of(sc.label).items()}
            for sc in study.scenarios
        }
    out["carpus"] = _carpus()
    return out


def _carpus() -> dict:
    """The carpus model's static numbers (paper 002's experiment 1, the fibres' rest lengths):
    no integration, so they are exact functions of the geometry, data and code."""
    from fivelink.carpus import build_carpus_model, parameter_check

    model = build_carpus_model()
    check = {
        r["posture"]: {"net_force_N": r["force_N"], "net_moment_Nmm": r["moment_Nmm"]}
        for r in parameter_check(model)
    }
    return {
        "check": check,
        "rest_length_sum_mm": float(sum(f.rest for f in model.fibres) * 1e3),
    }


if __name__ == "__main__":
    if "--write" not in sys.argv:
        sys.exit("usage: python -m tests.golden --write   (overwrites tests/reference/golden.json)")
    GOLDEN_FILE.write_text(json.dumps(compute(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN_FILE}")
