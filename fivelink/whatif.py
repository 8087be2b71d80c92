"""Clinical what-ifs: paralysis (named muscles or nerve-palsy presets), tendon transfers, and
moved or tilted hinge axes. Each builds a model variant; ``format_scenarios`` puts the intact
and the impaired thumb side by side.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .exceptions import DataFileError, InfeasibleLoad, InvalidValue, UnknownName
from .io import _Table, read_toml
from .spec import BODY_NAMES, JOINT_NAMES, PCSA_SETS, Block, ControlPoint, Skeleton, Tendon
from .units import CM2, DEG, MM

PALSY_FILE = Path(__file__).resolve().parent / "data" / "palsies.toml"


# --------------------------------------------------------------------------- palsies


@dataclass(frozen=True)
class Palsy:
    """Paralysed muscles (``remove``) and weakened ones (``pcsa_scale``: kept fraction)."""

    name: str
    description: str
    remove: tuple[str, ...]
    pcsa_scale: Mapping[str, float]
    source: str


def palsies() -> dict[str, Palsy]:
    """The shipped presets: low-median, ulnar, radial."""
    with open(PALSY_FILE, "rb") as fh:
        data = tomllib.load(fh)
    return {
        name: Palsy(
            name, d["description"], tuple(d["remove"]), dict(d.get("pcsa_scale", {})), d["source"]
        )
        for name, d in data.items()
    }


def palsy(name: str) -> Palsy:
    """A preset by name."""
    table = palsies()
    if name not in table:
        raise UnknownName("palsy", name, table)
    return table[name]


# --------------------------------------------------------------------------- transfers


@dataclass(frozen=True)
class Transfer:
    """A tendon transfer: a donor unit routed to a recipient's path.

    Attributes:
        name: Transfer name.
        donor: Name of the unit in the tables (a new unit, or an existing muscle).
        donor_is_existing: The donor is one of the model's muscles (its own unit is removed).
        pcsa: [m^2] per PCSA set.
        points: The donor's own control points up to where it joins the recipient.
        recipient: Muscle whose path the donor takes over distal of ``join_at``.
        join_at: A control point of the recipient.
    """

    name: str
    description: str
    donor: str
    donor_is_existing: bool
    pcsa: Mapping[str, float]
    pcsa_source: str
    points: tuple[ControlPoint, ...]
    recipient: str
    join_at: str
    source: str
    path: str = ""


def load_transfer(path, tendons: Sequence[Tendon]) -> Transfer:
    """Read a transfer file, or a shipped one by name (``transfers/<name>.toml``); errors
    name the file and key."""
    path = Path(path)
    if not path.suffix and not path.exists():
        from .io import available, resolve

        path = resolve("transfers", str(path)) if str(path) in available("transfers") else path
    root = _Table(path, read_toml(path))
    donor_t = root.table("donor")
    donor = donor_t.str("name")
    names = [t.name for t in tendons]
    existing = donor in names
    if existing:
        src = tendons[names.index(donor)]
        pcsa = dict(src.pcsa)
        pcsa_source = f"the donor's own PCSA ({src.name})"
    else:
        pt = donor_t.table("pcsa_cm2")
        pcsa = {s: pt.number(s, positive=True) * CM2 for s in PCSA_SETS}
        pcsa_source = donor_t.str("pcsa_source")
    route = root.table("route")
    recipient = route.str("recipient", names)
    rec = tendons[names.index(recipient)]
    join_at = route.str("join_at", [p.name for p in rec.points])
    points = []
    for pt in root.tables("points"):
        points.append(
            ControlPoint(
                name=pt.str("name"),
                body=pt.str("body", BODY_NAMES),
                position=pt.vector("position_mm") * MM,
                source=pt.str("source"),
            )
        )
    clash = {p.name for p in points} & {p.name for p in rec.points}
    if clash:
        raise DataFileError(
            path, f"key 'points': names {sorted(clash)} are already control points of {recipient}"
        )
    _recipient_tail(rec, join_at, path)  # validates that the join point can start a tail
    return Transfer(
        name=root.str("name"),
        description=root.str("description", default=""),
        donor=donor,
        donor_is_existing=existing,
        pcsa=pcsa,
        pcsa_source=pcsa_source,
        points=tuple(points),
        recipient=recipient,
        join_at=join_at,
        source=root.str("source"),
        path=str(path),
    )


def _recipient_tail(rec: Tendon, join_at: str, path) -> list[Block]:
    """The recipient's blocks distal of ``join_at`` (an A block containing it is cut there)."""
    tail, started = [], False
    for b in rec.blocks:
        if started:
            tail.append(b)
        elif join_at in b.points:
            k = b.points.index(join_at)
            if k == len(b.points) - 1:
                started = True  # the join point ends this block; the next ones follow
            elif b.kind == "A":
                tail.append(dataclasses.replace(b, points=b.points[k:]))
                started = True
            elif k == 0:
                tail.append(b)
                started = True
            else:
                raise DataFileError(
                    path,
                    f"key 'route.join_at': '{join_at}' lies inside a {b.kind} block of {rec.name}",
                )
    if not started:
        raise DataFileError(path, f"key 'route.join_at': '{join_at}' is not on {rec.name}'s path")
    return tail


def transferred_tendon(transfer: Transfer, tendons: Sequence[Tendon]) -> Tendon:
    """The new muscle-tendon unit: donor points, then the recipient's path from ``join_at``."""
    rec = next(t for t in tendons if t.name == transfer.recipient)
    tail = _recipient_tail(rec, transfer.join_at, transfer.path)
    lead = Block(kind="A", points=(*(p.name for p in transfer.points), transfer.join_at))
    blocks = (lead, *tail) if len(lead.points) > 1 else tuple(tail)
    # merge two leading A blocks into one straight polyline
    if len(blocks) > 1 and blocks[0].kind == "A" and blocks[1].kind == "A":
        blocks = (Block("A", blocks[0].points + blocks[1].points[1:]), *blocks[2:])
    used = {n for b in blocks for n in (*b.points, b.before, b.after) if n}
    points = tuple(transfer.points) + tuple(p for p in rec.points if p.name in used)
    return Tendon(
        name=transfer.donor,
        pattern="".join(b.kind for b in blocks),
        points=points,
        blocks=blocks,
        pcsa=transfer.pcsa,
        pcsa_source={s: transfer.pcsa_source for s in PCSA_SETS},
        description=f"{transfer.name}: {transfer.donor} to {transfer.recipient}",
        pattern_note=f"transfer {transfer.name}",
        path=transfer.path,
    )


def apply_transfers(tendons: Sequence[Tendon], transfers: Sequence[Transfer]) -> tuple[Tendon, ...]:
    """Tendons with each transferred unit added (an existing donor's own unit replaced)."""
    out = list(tendons)
    for tr in transfers:
        new = transferred_tendon(tr, tendons)
        if tr.donor_is_existing:
            out = [t for t in out if t.name != tr.donor]
        out.append(new)
    return tuple(out)


# --------------------------------------------------------------------------- moved axes

DIRECTIONS = {
    "volar": (1, 0, 0),
    "dorsal": (-1, 0, 0),
    "proximal": (0, 1, 0),
    "distal": (0, -1, 0),
    "radial": (0, 0, 1),
    "ulnar": (0, 0, -1),
}


def parse_axis_spec(text: str) -> tuple[str, dict]:
    """``cmc_aa:offset_mm=2,toward=volar,tilt_deg=5,tilt_about=y`` -> (joint, options)."""
    joint, sep, rest = text.partition(":")
    if joint not in JOINT_NAMES:
        raise UnknownName("joint", joint, JOINT_NAMES)
    if not sep or not rest:
        raise InvalidValue(
            f"--axis {text}: expected JOINT:offset_mm=..,toward=..,tilt_deg=..,tilt_about=x|y|z"
        )
    opts: dict = {}
    valid = {"offset_mm", "toward", "tilt_deg", "tilt_about", "dx_mm", "dy_mm", "dz_mm"}
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        key = key.strip()
        if key not in valid or not eq:
            raise InvalidValue(
                f"--axis {text}: unknown or empty option '{item}'; valid: {', '.join(sorted(valid))}"
            )
        if key in ("toward", "tilt_about"):
            opts[key] = value.strip()
        else:
            try:
                opts[key] = float(value)
            except ValueError:
                raise InvalidValue(f"--axis {text}: {key}='{value}' is not a number") from None
            if not math.isfinite(opts[key]):
                raise InvalidValue(f"--axis {text}: {key}={value} is not finite")
    return joint, opts


def perturb_axis(
    skeleton: Skeleton,
    joint: str,
    *,
    offset_mm: float = 0.0,
    toward: str = "volar",
    tilt_deg: float = 0.0,
    tilt_about: str = "y",
    dx_mm: float = 0.0,
    dy_mm: float = 0.0,
    dz_mm: float = 0.0,
) -> Skeleton:
    """A skeleton with one hinge axis moved and/or tilted (a disease-state study).

    Args:
        skeleton: The model to change.
        joint: The hinge.
        offset_mm: Move the axis point this far [mm] ``toward`` volar, dorsal, proximal,
            distal, radial or ulnar (trapezium frame at the reference posture).
        tilt_deg: Turn the axis direction by this angle [deg] about the trapezium-frame axis
            ``tilt_about`` (x, y or z).
        dx_mm, dy_mm, dz_mm: A further translation of the axis point [mm].
    """
    if toward not in DIRECTIONS:
        raise UnknownName("direction", toward, DIRECTIONS)
    if tilt_about not in ("x", "y", "z"):
        raise UnknownName("tilt axis", tilt_about, ("x", "y", "z"))
    j = skeleton.joint(joint)
    shift = (
        offset_mm * np.array(DIRECTIONS[toward], dtype=float) + np.array([dx_mm, dy_mm, dz_mm])
    ) * MM
    k = np.eye(3)["xyz".index(tilt_about)]
    th = tilt_deg * DEG
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rot = np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * (kx @ kx)
    moved = dataclasses.replace(j, point=j.point + shift, direction=rot @ j.direction)
    joints = tuple(moved if x.name == joint else x for x in skeleton.joints)
    return dataclasses.replace(skeleton, joints=joints, name=f"{skeleton.name} ({joint} moved)")


# --------------------------------------------------------------------------- side by side


@dataclass(frozen=True)
class Scenario:
    """One column of a what-if comparison."""

    label: str
    pm: object
    results: dict


def _forces(pm, res) -> dict[str, float]:
    from .report import muscle_table

    return {m: v[0] for m, v in muscle_table(pm, res.solution).items()}


def restoration(intact, impaired, repaired) -> str:
    """How much of the intact balance a transfer restores, by the sum of squared stress
    J: (J_impaired - J_repaired) / (J_impaired - J_intact); or the change of feasibility."""
    ok = [not isinstance(r, InfeasibleLoad) for r in (intact, impaired, repaired)]
    if not ok[0]:
        return "intact thumb cannot hold it"
    if not ok[2]:
        return "still unbalanced"
    if not ok[1]:
        return f"restores balance (impaired: unbalanced); J = {repaired.solution.objective:.0f} vs intact {intact.solution.objective:.0f} (N/cm^2)^2"
    j0, j1, j2 = (r.solution.objective for r in (intact, impaired, repaired))
    if j1 - j0 <= 1e-12 * max(j0, 1.0):
        return "impairment costs nothing here"
    return f"restores {100 * (j1 - j2) / (j1 - j0):.0f} % of the stress cost of the impairment"


def format_scenarios(scenarios: Sequence[Scenario], load_n: float) -> str:
    """Per posture: muscle forces [N], joint forces |F| [N] and sum of squared stress, one
    column per scenario; an unbalanced posture shows which hinges cannot be balanced."""
    from .tables import format_table

    out = [f"What-if, {load_n:g} N load. Columns: " + " | ".join(s.label for s in scenarios)]
    postures = list(scenarios[0].results)
    for posture in postures:
        out += ["", f"{posture}"]
        cols = [s.results[posture] for s in scenarios]
        names = []
        for s in scenarios:
            names += [n for n in s.pm.names if n not in names]
        rows = []
        for m in names:
            row = [m]
            for s, r in zip(scenarios, cols, strict=True):
                if isinstance(r, InfeasibleLoad):
                    row.append("-")
                elif m in s.pm.names:
                    row.append(f"{_forces(s.pm, r)[m]:.1f}")
                else:
                    row.append("")
            rows.append(row)
        for surf, label in (("cmc", "|F| CMC [N]"), ("mp", "|F| MP [N]"), ("ip", "|F| IP [N]")):
            rows.append(
                [
                    label,
                    *(
                        "-"
                        if isinstance(r, InfeasibleLoad)
                        else f"{np.linalg.norm(r.reactions[surf].force):.1f}"
                        for r in cols
                    ),
                ]
            )
        rows.append(
            [
                "sum stress^2 [(N/cm^2)^2]",
                *(
                    "-" if isinstance(r, InfeasibleLoad) else f"{r.solution.objective:.0f}"
                    for r in cols
                ),
            ]
        )
        out.append(format_table(["muscle force [N]", *(s.label for s in scenarios)], rows))
        for s, r in zip(scenarios, cols, strict=True):
            if isinstance(r, InfeasibleLoad):
                hinges = ", ".join(
                    f"{j} ({v:+.1f} N·mm)"
                    for j, v in zip(r.dof_names, r.residual_nmm, strict=True)
                    if j in r.unbalanced
                )
                out.append(f"  {s.label}: cannot be balanced; unbalanced hinges {hinges}")
        if len(scenarios) >= 3:
            out.append(f"  {scenarios[2].label}: {restoration(cols[0], cols[1], cols[2])}")
    return "\n".join(out)


__all__ = [
    "Palsy",
    "Scenario",
    "Transfer",
    "apply_transfers",
    "format_scenarios",
    "load_transfer",
    "palsies",
    "palsy",
    "parse_axis_spec",
    "perturb_axis",
    "restoration",
    "transferred_tendon",
]
