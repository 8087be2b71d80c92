"""The paper's experiments on the CMC1 model (section III) and fixed axes beside them.

* :func:`single_muscle_table`: each muscle alone on the paper's ramp, against the paper's
  statements and the literature it cites; :func:`rom`: the four muscle groups' range of
  motion; both measured before any dislocation (:attr:`Simulation.dislocated_at`).
* :func:`fixed_axes`: the finite helical axes of the simulated flexion-extension and
  abduction-adduction beside the five-link model's CMC axes.
"""

from __future__ import annotations

import time
from collections.abc import Mapping

import numpy as np

from .model import CmcModel, build_cmc_model
from .sim import MM, Simulation, ramp, simulate


def single_muscle_table(model: CmcModel | None = None, **kw) -> list[dict]:
    """Each muscle alone on the paper's ramp (0 at 0.1 s, 3.3 /s to 1), 0.5 s: the final
    flexion and abduction and their signs against the paper's statements and the literature."""
    model = model or build_cmc_model()
    paper = model.data["single"]["paper"]
    lit = model.data["single"]["literature"]
    rows = []
    for m in model.muscle_groups:
        s = simulate(model, {m: ramp(0.1, 3.3)}, **kw)
        k = s.intact
        fe, aa = float(s.flexion_deg[k][-1]), float(s.abduction_deg[k][-1])
        rows.append(
            {
                "muscle": m,
                "flexion_deg": fe,
                "abduction_deg": aa,
                "pronation_deg": float(s.pronation_deg[k][-1]),
                "dislocated_at_s": s.dislocated_at,
                "paper": paper.get(m, {}),
                "literature": lit.get(m, paper.get(m, {})),
                "wall_s": s.wall_s,
            }
        )
    return rows


def rom(model: CmcModel | None = None, **kw) -> dict:
    """The paper's range of motion: each group ramped to full activation within 0.3 s, 0.5 s
    simulated; the largest angle each reaches."""
    model = model or build_cmc_model()
    groups = model.data["rom"]["groups"]
    wall = time.perf_counter()
    reach = {}
    sims = {}
    for g, muscles in groups.items():
        s = simulate(model, {m: ramp(0.0, 1 / 0.3) for m in muscles}, **kw)
        sims[g] = s
        k = s.intact  # up to a dislocation
        if g == "flexion":
            reach[g] = float(s.flexion_deg[k].max())
        elif g == "extension":
            reach[g] = float(-s.flexion_deg[k].min())
        elif g == "abduction":
            reach[g] = float(s.abduction_deg[k].max())
        else:
            reach[g] = float(-s.abduction_deg[k].min())
    out = {
        "flexion_deg": reach["flexion"],
        "extension_deg": reach["extension"],
        "abduction_deg": reach["abduction"],
        "adduction_deg": reach["adduction"],
        "fe_range_deg": reach["flexion"] + reach["extension"],
        "aa_range_deg": reach["abduction"] + reach["adduction"],
        "simulated_s": float(sum(s.t[-1] for s in sims.values())),
        "wall_s": time.perf_counter() - wall,
        "paper_deg": dict(model.data["rom"]["paper_deg"]),
        "dislocated_at_s": {g: s.dislocated_at for g, s in sims.items()},
    }
    out["_sims"] = sims
    return out


def helical_axis(r0, p0, r1, p1):
    """Finite helical axis of the motion (r0, p0) -> (r1, p1) of a body's COM: unit
    direction, a point on it [m], the rotation angle [rad] and the slide along it [m]."""
    from scipy.spatial.transform import Rotation

    rel = r1 @ r0.T
    rv = Rotation.from_matrix(rel).as_rotvec()
    angle = float(np.linalg.norm(rv))
    if angle < 1e-9:
        return None
    n = rv / angle
    d = p1 - rel @ p0  # the displacement of the world origin under the motion
    slide = float(d @ n)
    # point c on the axis: (I - rel) c = d - slide n, least squares (rank 2)
    c = np.linalg.lstsq(np.eye(3) - rel, d - slide * n, rcond=None)[0]
    c = c - (c @ n) * n
    return n, c, angle, slide


def fixed_axes(model: CmcModel | None = None, sims: Mapping[str, Simulation] | None = None) -> dict:
    """The simulated flexion-extension and abduction-adduction (the ROM runs) as finite helical
    axes, against the five-link model's cmc_fe and cmc_aa axes: angle between the directions
    [deg], distance between the lines [mm], and the translation error [mm] a rotation about the
    five-link axis by the same angle makes at the MC1 centre of mass along the simulated path."""
    from ..io import load_skeleton

    model = model or build_cmc_model()
    sims = sims or rom(model)["_sims"]
    skel = load_skeleton()
    out: dict[str, dict | None] = {}
    for name, (a, b, joint) in {
        "flexion-extension": ("flexion", "extension", "cmc_fe"),
        "abduction-adduction": ("abduction", "adduction", "cmc_aa"),
    }.items():
        sa, sb = sims[a], sims[b]
        ia_, ib_ = sa.intact, sb.intact  # before any dislocation
        ka = int(
            np.argmax(np.abs((sa.flexion_deg if joint == "cmc_fe" else sa.abduction_deg)[ia_]))
        )
        kb = int(
            np.argmax(np.abs((sb.flexion_deg if joint == "cmc_fe" else sb.abduction_deg)[ib_]))
        )
        ax = helical_axis(sb.rotations[kb], sb.positions[kb], sa.rotations[ka], sa.positions[ka])
        j = skel.joint(joint)
        if ax is None:
            out[name] = None
            continue
        n, c, angle, slide = ax
        u = j.direction / np.linalg.norm(j.direction)
        cos = abs(float(n @ u))
        w = np.cross(n, u)
        dist = (
            abs((j.point - c) @ w) / np.linalg.norm(w)
            if np.linalg.norm(w) > 1e-9
            else np.linalg.norm(np.cross(j.point - c, n))
        )
        # translation error of the fixed five-link axis along both runs
        errs = []
        from scipy.spatial.transform import Rotation

        for s in (sa, sb):
            k = s.intact
            for r, p in zip(s.rotations[k], s.positions[k], strict=True):
                rel = r @ s.rotations[0].T
                th = float(Rotation.from_matrix(rel).as_rotvec() @ u)
                rr = Rotation.from_rotvec(th * u).as_matrix()
                pred = j.point + rr @ (s.positions[0] - j.point)
                errs.append(np.linalg.norm(pred - p) / MM)
        out[name] = {
            "five_link_axis": joint,
            "angle_between_deg": float(np.degrees(np.arccos(min(cos, 1.0)))),
            "distance_mm": float(dist / MM),
            "helical_angle_deg": float(np.degrees(angle)),
            "helical_slide_mm": float(slide / MM),
            "translation_error_max_mm": float(max(errs)),
            "translation_error_rms_mm": float(np.sqrt(np.mean(np.square(errs)))),
        }
    return out
