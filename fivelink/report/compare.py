"""Our Tables 1-3 next to the paper's, cell by cell, with the recruitment check and the
paper's claims. The paper's numbers are package data (``data/paper.toml``) with their source.

Both models are linear in the load, so the paper's 10 N values are scaled to the load asked
for. Nothing here feeds back into the model: this is a report, not a fit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..io import load_paper
from ..spec_whatif import PaperValues
from ..study import Outcome
from ..units import N_MM
from .export import muscle_table
from .tables import format_table

#: A muscle counts as recruited above this force [N] (for a 10 N load; scaled with the load).
RECRUIT_N = 5.0


@dataclass(frozen=True)
class Comparison:
    """Cell-by-cell comparison. Lists hold (posture, name, ours, paper, ...) tuples."""

    load_n: float
    threshold_n: float
    muscles: list[
        tuple[str, str, float, float, bool]
    ]  # posture, muscle, ours, paper, recruitment agrees
    joint_forces: list[tuple[str, str, float, float]]  # posture, surface, ours, paper
    cmc_moments: list[tuple[str, float, float]]  # posture, ours, paper
    cmc_ratio: dict[str, float]  # posture -> |F_cmc| / load
    compressive: dict[str, dict[str, bool]]  # posture -> surface -> compression > shear
    emg: dict[str, list[tuple[str, bool]]]  # posture -> (EMG-active muscle, active in ours)
    infeasible: tuple[str, ...]
    paper: PaperValues

    @property
    def recruitment_agree(self) -> tuple[int, int]:
        """(agreeing cells, cells)."""
        return sum(int(r[4]) for r in self.muscles), len(self.muscles)


def compare_paper(
    results: Mapping[str, Outcome],
    load_n: float,
    paper: PaperValues | None = None,
) -> Comparison:
    """Compare solved postures with the paper (postures the paper has, in its order)."""
    paper = paper or load_paper()
    k = load_n / paper.load_n
    threshold = RECRUIT_N * k
    muscles, joints, moments, ratio, compressive, emg, infeasible = [], [], [], {}, {}, {}, []
    for c, posture in enumerate(paper.postures):
        res = results.get(posture)
        if res is None or not res.ok:
            infeasible.append(posture)
            continue
        ours = muscle_table(res)
        for m, values in paper.muscle_forces.items():
            f, p = ours[m][0], values[c] * k
            muscles.append((posture, m, f, p, (f > threshold) == (p > threshold)))
        for s, values in paper.joint_forces.items():
            joints.append(
                (posture, s, float(np.linalg.norm(res.reactions[s].force)), values[c] * k)
            )
        moments.append(
            (
                posture,
                float(np.linalg.norm(res.reactions["cmc"].moment) / N_MM),
                paper.cmc_moments[c] * k,
            )
        )
        if load_n > 0:
            ratio[posture] = float(np.linalg.norm(res.reactions["cmc"].force) / load_n)
        compressive[posture] = {
            s: res.reactions[s].compression > res.reactions[s].shear for s in ("cmc", "mp", "ip")
        }
        if posture in paper.emg:
            emg[posture] = [(m, ours[m][0] > threshold) for m in paper.emg[posture]]
    return Comparison(
        load_n,
        threshold,
        muscles,
        joints,
        moments,
        ratio,
        compressive,
        emg,
        tuple(infeasible),
        paper,
    )


def format_comparison(c: Comparison) -> str:
    """The comparison as text tables and a summary line."""
    postures = [p for p in c.paper.postures if p not in c.infeasible]
    out = [
        f"fivelink vs {c.paper.source}; load {c.load_n:g} N (paper values scaled from 10 N);"
        f" recruited = force > {c.threshold_n:g} N",
        "",
        "Table 1  Muscle forces [N]: ours / paper (difference); * = recruitment differs",
    ]
    rows = []
    for m in c.paper.muscle_forces:
        row = [m]
        for p in postures:
            _, _, f, q, agree = next(r for r in c.muscles if r[0] == p and r[1] == m)
            row.append(f"{f:6.1f} / {q:5.1f} ({f - q:+6.1f}){'' if agree else ' *'}")
        rows.append(row)
    out.append(format_table(["muscle", *(f"{p} [N]" for p in postures)], rows))
    out += ["", "Table 2  Joint force |F| [N]: ours / paper (ours / paper ratio)"]
    rows = []
    for s in ("cmc", "mp", "ip"):
        row = [s.upper()]
        for p in postures:
            _, _, f, q = next(r for r in c.joint_forces if r[0] == p and r[1] == s)
            row.append(f"{f:6.1f} / {q:5.1f} ({f / q:4.2f})")
        rows.append(row)
    out.append(format_table(["joint", *(f"{p} [N]" for p in postures)], rows))
    out += [
        "",
        "Table 3  Trapezium (CMC) reaction moment |M| [N·mm]: ours / paper (the paper's MP and IP rows are garbled in the source text)",
    ]
    out.append(
        format_table(
            ["joint", *(f"{p} [N·mm]" for p in postures)],
            [
                [
                    "CMC",
                    *(
                        f"{f:7.1f} / {q:6.1f}"
                        for p2 in postures
                        for (pp, f, q) in c.cmc_moments
                        if pp == p2
                    ),
                ]
            ],
        )
    )
    lo, hi = c.paper.cmc_ratio
    out += ["", f"Claim: trapezium force {lo:g} to {hi:g} x the load"]
    out.append(
        "  ours: "
        + ", ".join(
            f"{p} {r:.1f}x{'' if lo <= r <= hi else ' (outside)'}" for p, r in c.cmc_ratio.items()
        )
    )
    out.append("Claim: MP and IP reactions mostly compressive (compression > shear)")
    out.append(
        "  ours: "
        + ", ".join(
            f"{p} MP {'yes' if v['mp'] else 'no'}, IP {'yes' if v['ip'] else 'no'}"
            for p, v in c.compressive.items()
        )
    )
    out.append("EMG (Cooney et al.): muscles active in the EMG, and whether ours recruits them")
    for p, rows_ in c.emg.items():
        out.append(f"  {p}: " + ", ".join(f"{m} {'yes' if a else 'no'}" for m, a in rows_))
    n_agree, total = c.recruitment_agree
    emg_yes = sum(int(a) for rows_ in c.emg.values() for _, a in rows_)
    emg_all = sum(len(rows_) for rows_ in c.emg.values())
    summary = (
        f"Summary: recruitment agrees in {n_agree}/{total} cells; EMG-active muscles recruited {emg_yes}/{emg_all}; "
        "CMC force / load " + ", ".join(f"{p} {r:.1f}x" for p, r in c.cmc_ratio.items())
    )
    if c.infeasible:
        summary += f"; infeasible: {', '.join(c.infeasible)}"
    out += ["", summary]
    return "\n".join(out)
