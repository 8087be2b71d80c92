"""How far to trust the model: the validation table of ``compare-paper``.

Per posture, for the load asked for: the trapezium force / load against the paper's 6-24x;
the largest muscle force per 10 N of load; recruitment against the paper's Table 1 and against
Cooney's EMG as agreement, Cohen's kappa and true positives (with what random recruitment of the
same counts would score); robustness to the posture: 500 random perturbations of the five
angles within +-15 deg (inside the joint ranges), the share that cannot be balanced and the 95th
percentile of the largest muscle force; and the moment-arm signs against the muscles' measured
roles (``data/roles.toml``, Smutz et al. 1998). Nothing here feeds back into the model.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..io.toml import Table, read_toml
from ..paths import PathModel, lengths_and_moment_arms
from ..spec import Posture
from ..spec_whatif import PaperValues
from ..study import Outcome
from ..units import DEG, MM
from .export import muscle_table
from .tables import format_table

ROLES_FILE = Path(__file__).resolve().parent.parent / "data" / "roles.toml"
#: Perturbations per posture and their half-width [deg] (the issue's robustness measure).
N_PERTURB = 500
PERTURB_DEG = 15.0


@dataclass(frozen=True)
class Roles:
    """Expected moment-arm signs per muscle: muscle -> {dof: +1/-1}; the role text; source."""

    signs: Mapping[str, Mapping[str, int]]
    text: Mapping[str, str]
    min_arm_mm: float
    source: str


def load_roles(path: Path = ROLES_FILE) -> Roles:
    root = Table(path, read_toml(path))
    rt = root.table("roles")
    signs, text = {}, {}
    for m in rt.data:
        t = rt.table(m)
        text[m] = t.str("role")
        signs[m] = {k: int(v) for k, v in t.data.items() if k != "role"}
        for k, v in signs[m].items():
            if v not in (-1, 1):
                raise t.fail(k, f"a role sign is +1 or -1, got {v}")
    return Roles(signs, text, root.number("min_arm_mm", positive=True), root.str("source"))


@dataclass(frozen=True)
class Agreement:
    """Recruitment (recruited or not, per cell) of ours against a reference."""

    cells: int
    agree: int
    true_pos: int  # recruited in both
    ref_pos: int  # recruited in the reference
    our_pos: int
    chance: float  # expected agreeing cells for random recruitment with the same counts

    @property
    def kappa(self) -> float:
        """Cohen's kappa: (observed - chance) / (cells - chance)."""
        return (
            (self.agree - self.chance) / (self.cells - self.chance)
            if self.cells > self.chance
            else float("nan")
        )


def agreement(ours: Sequence[bool], ref: Sequence[bool]) -> Agreement:
    o, r = np.asarray(ours, dtype=bool), np.asarray(ref, dtype=bool)
    n = o.size
    po, pr = o.mean() if n else 0.0, r.mean() if n else 0.0
    chance = n * (po * pr + (1 - po) * (1 - pr))
    return Agreement(
        n, int((o == r).sum()), int((o & r).sum()), int(r.sum()), int(o.sum()), float(chance)
    )


@dataclass(frozen=True)
class Robustness:
    samples: int
    unbalanced: int
    p95_max_force_n: float  # 95th percentile of the largest muscle force of the balanced ones

    @property
    def share_unbalanced(self) -> float:
        return self.unbalanced / self.samples


def robustness(
    paths: PathModel,
    posture: Posture,
    load_n: float,
    *,
    n: int = N_PERTURB,
    half_width_deg: float = PERTURB_DEG,
    seed: int = 0,
    **settings,
) -> Robustness:
    """Solve ``n`` postures drawn uniformly within +-``half_width_deg`` of ``posture`` in
    every angle (clipped to the joint ranges; seeded) under its load."""
    from ..batch import solve_batch

    skel = paths.thumb.skeleton
    rng = np.random.default_rng(seed)
    q = posture.q + rng.uniform(-1.0, 1.0, size=(n, 5)) * half_width_deg * DEG
    q = np.clip(q, skel.lower, skel.upper)
    res = solve_batch(paths, q, load_n=load_n, posture=posture, **settings)
    fmax = res.forces_N[res.ok].max(axis=1) if res.ok.any() else np.array([np.nan])
    return Robustness(n, int((~res.ok).sum()), float(np.percentile(fmax, 95)))


def role_signs(paths: PathModel, q: np.ndarray, roles: Roles) -> list[tuple[str, str, float, int]]:
    """(muscle, dof, moment arm [mm], expected sign) for every role of every muscle present."""
    _, arms = lengths_and_moment_arms(paths, q)
    out = []
    for m, signs in roles.signs.items():
        if m not in paths.names:
            continue
        for dof, sign in signs.items():
            if dof in paths.thumb.dof_names:
                r = arms[paths.names.index(m), paths.thumb.dof_names.index(dof)] / MM
                out.append((m, dof, float(r), sign))
    return out


@dataclass(frozen=True)
class Validation:
    load_n: float
    postures: tuple[str, ...]
    cmc_ratio: Mapping[str, float]
    max_force_per_10n: Mapping[str, tuple[str, float]]  # posture -> (muscle, force per 10 N)
    vs_paper: Agreement
    vs_emg: Agreement
    emg_postures: tuple[str, ...]
    robust: Mapping[str, Robustness]
    signs: Mapping[str, list[tuple[str, str, float, int]]]
    roles: Roles
    paper: PaperValues
    threshold_n: float

    def sign_ok(self, r: float, s: int) -> bool:
        return s * r > self.roles.min_arm_mm


def validate(
    outcomes: Mapping[str, Outcome],
    postures: Mapping[str, Posture],
    load_n: float,
    paper: PaperValues,
    threshold_n: float,
    *,
    roles: Roles | None = None,
    n_perturb: int = N_PERTURB,
    **settings,
) -> Validation:
    """The validation of solved ``outcomes`` (postures the paper has) at ``load_n``."""
    roles = roles or load_roles()
    names = tuple(p for p in paper.postures if p in outcomes and outcomes[p].ok)
    k = load_n / paper.load_n
    ratio, fmax, robust, signs = {}, {}, {}, {}
    ours_p, ref_p, ours_e, ref_e = [], [], [], []
    for c, p in enumerate(paper.postures):
        if p not in names:
            continue
        res = outcomes[p]
        table = muscle_table(res)
        ratio[p] = float(np.linalg.norm(res.reactions["cmc"].force) / load_n)
        m_max = max(table, key=lambda m: table[m][0])
        fmax[p] = (m_max, table[m_max][0] * 10.0 / load_n)
        for m, values in paper.muscle_forces.items():
            ours_p.append(table[m][0] > threshold_n)
            ref_p.append(values[c] * k > threshold_n)
        if p in paper.emg:
            for m in paper.muscle_forces:
                ours_e.append(table[m][0] > threshold_n)
                ref_e.append(m in paper.emg[p])
        paths = res.paths
        robust[p] = robustness(paths, postures[p], load_n, n=n_perturb, **settings)
        signs[p] = role_signs(paths, postures[p].q, roles)
    return Validation(
        load_n=load_n,
        postures=names,
        cmc_ratio=ratio,
        max_force_per_10n=fmax,
        vs_paper=agreement(ours_p, ref_p),
        vs_emg=agreement(ours_e, ref_e),
        emg_postures=tuple(p for p in names if p in paper.emg),
        robust=robust,
        signs=signs,
        roles=roles,
        paper=paper,
        threshold_n=threshold_n,
    )


def _rows(v: Validation) -> list[list[str]]:
    """One row per posture: CMC force / load, largest muscle per 10 N, robustness, signs."""
    lo, hi = v.paper.cmc_ratio
    rows = []
    for p in v.postures:
        r = v.cmc_ratio[p]
        m, f = v.max_force_per_10n[p]
        rb = v.robust[p]
        s = v.signs[p]
        ok = sum(int(v.sign_ok(a, e)) for _, _, a, e in s)
        rows.append(
            [
                p,
                f"{r:.1f}{'' if lo <= r <= hi else ' (outside)'}",
                f"{f:.1f} {m}",
                f"{100 * rb.share_unbalanced:.1f}",
                f"{rb.p95_max_force_n * 10.0 / v.load_n:.1f}",
                f"{ok}/{len(s)}",
            ]
        )
    return rows


def _headers(v: Validation) -> list[str]:
    lo, hi = v.paper.cmc_ratio
    return [
        "posture",
        f"CMC force / load [-] (paper {lo:g}-{hi:g})",
        "largest muscle force per 10 N [N]",
        f"unbalanced of {N_PERTURB} +-{PERTURB_DEG:g} deg [%]",
        "95th pct largest force per 10 N [N]",
        "moment-arm signs as roles",
    ]


def validation_markdown(v: Validation) -> str:
    """The validation as Markdown (``fivelink compare-paper --markdown``: the docs' table, written
    by the command, never typed): the table and the recruitment and sign lines."""
    rows = [[r[0].replace("-", " "), *r[1:]] for r in _rows(v)]
    out = ["| " + " | ".join(_headers(v)) + " |", "|" + "---|" * len(rows[0])]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    out.append("")
    out += [f"- {line}" for line in _findings(v)]
    return "\n".join(out)


def _findings(v: Validation) -> list[str]:
    """The recruitment lines (paper Table 1, Cooney's EMG) and the moment-arm signs line."""
    out = []
    for name, a, what in (
        ("paper Table 1", v.vs_paper, f"{len(v.postures)} postures x 9 muscles"),
        (
            "Cooney EMG",
            v.vs_emg,
            f"{', '.join(v.emg_postures)} x 9 muscles; muscles the EMG does not list count as inactive",
        ),
    ):
        out.append(
            f"Recruitment vs {name} ({what}; recruited = force > {v.threshold_n:g} N): "
            f"agreement {a.agree}/{a.cells} (random recruitment with the same counts: "
            f"{a.chance:.1f}), Cohen's kappa {a.kappa:+.2f}, recruited in both {a.true_pos} "
            f"of {a.ref_pos} (ours recruits {a.our_pos})"
        )
    wrong = [
        f"{p} {m} {dof} {a:+.1f} mm (role: {v.roles.text[m]})"
        for p in v.postures
        for m, dof, a, e in v.signs[p]
        if not v.sign_ok(a, e)
    ]
    out.append(
        f"Moment-arm signs vs roles (Smutz et al. 1998; > {v.roles.min_arm_mm:g} mm in the "
        "role's sense): " + ("all agree" if not wrong else "disagree: " + "; ".join(wrong))
    )
    return out


def format_validation(v: Validation) -> str:
    return "\n".join(
        [
            "Validation (nothing here is fitted; see the docs' page 'What agrees with the paper')",
            format_table(_headers(v), _rows(v)),
            *_findings(v),
        ]
    )


@dataclass(frozen=True)
class LoadSweep:
    """The largest muscle force and the CMC force against the load direction's angle."""

    posture: str
    angles_deg: np.ndarray
    ok: np.ndarray
    max_force_n: np.ndarray  # per sample (nan where unbalanced)
    max_muscle: tuple[str, ...]
    cmc_ratio: np.ndarray
    load_n: float
    chosen_deg: float


def load_direction_sweep(
    paths: PathModel,
    posture: Posture,
    angles_deg: np.ndarray,
    load_n: float = 10.0,
    **settings,
) -> LoadSweep:
    """Solve ``posture`` with its load turned to each angle [deg] of its direction plane
    (the posture file's ``direction_from`` / ``direction_toward``), one batch."""
    from ..batch import solve_batch
    from ..exceptions import InvalidValue

    load = posture.load
    if load is None or load.plane is None or load.angle is None:
        raise InvalidValue(
            f"posture '{posture.name}' gives its load direction as a fixed vector; "
            "a sweep needs direction_from, direction_toward and direction_angle_deg"
        )
    a = np.asarray(angles_deg, dtype=float) * DEG
    e1, e2 = load.plane
    geo = paths.geometry_template(load).with_load_direction(
        np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2
    ).vector
    q = np.tile(posture.q, (a.size, 1))
    res = solve_batch(paths, q, load_n=load_n, posture=posture, geometry=geo, **settings)
    fmax = np.where(res.ok, res.forces_N.max(axis=1), np.nan)
    which = tuple(
        res.muscles[int(i)] if ok else "-"
        for i, ok in zip(res.forces_N.argmax(axis=1), res.ok, strict=True)
    )
    cmc = np.linalg.norm(res.reaction_forces_N[:, 0, :], axis=1) / load_n
    return LoadSweep(
        posture.name,
        np.asarray(angles_deg, dtype=float),
        res.ok.copy(),
        fmax,
        which,
        np.where(res.ok, cmc, np.nan),
        load_n,
        float(load.angle / DEG),
    )
