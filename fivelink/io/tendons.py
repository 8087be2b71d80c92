"""Tendon files (``tendons/<NAME>.toml``): control points, building blocks, PCSA."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from ..blocks import BLOCK_KINDS
from ..exceptions import DataFileError, InvalidValue
from ..resources import data_dir
from ..spec import (
    BODY_NAMES,
    JOINT_NAMES,
    MUSCLE_NAMES,
    TENDON_PCSA_SETS,
    Block,
    ControlPoint,
    Tendon,
)
from ..units import CM2, MM
from .capacity import add_capacity_pcsa
from .datakeys import TENDON
from .toml import Table, available, check_keys, read_toml, resolve


def load_tendon(name_or_path: str | Path, directory: str | Path | None = None) -> Tendon:
    """Load one muscle-tendon unit (``tendons/<NAME>.toml``)."""
    path = resolve("tendons", name_or_path, directory)
    raw = read_toml(path)
    check_keys(raw, TENDON, path)
    root = Table(path, raw)
    name = root.name_of_file()
    points = []
    seen: set[str] = set()
    for pt in root.tables("points"):
        pname = pt.str("name")
        if pname in seen:
            raise pt.fail("name", f"duplicate control point '{pname}'")
        seen.add(pname)
        points.append(
            ControlPoint(
                name=pname,
                body=pt.str("body", BODY_NAMES),
                position=pt.point_mm("position_mm") * MM,
                source=pt.str("source"),
            )
        )
    blocks = []
    for bt in root.tables("blocks"):
        kind = bt.str("kind", BLOCK_KINDS)
        rules = BLOCK_KINDS[kind]
        pts = bt.str_list("points")
        for p in pts:
            if p not in seen:
                raise bt.fail(
                    "points", f"unknown control point '{p}'; defined: {', '.join(sorted(seen))}"
                )
        joint = bt.str("joint", JOINT_NAMES) if bt.has("joint") else None
        before = bt.str("before", sorted(seen)) if bt.has("before") else None
        after = bt.str("after", sorted(seen)) if bt.has("after") else None
        if rules.polyline and len(pts) < 2:
            raise bt.fail("points", f"block {kind} needs at least two points")
        if not rules.polyline and len(pts) != 2:
            raise bt.fail("points", f"block {kind} spans exactly two points (start, end)")
        if rules.needs_joint and joint is None:
            raise DataFileError(
                path, f"missing key '{bt.prefix}joint' (block {kind} crosses a hinge)"
            )
        if rules.needs_tangents and (before is None or after is None):
            raise DataFileError(
                path,
                f"missing key '{bt.prefix}{'before' if before is None else 'after'}' "
                f"(block {kind} takes its tangents from the neighbouring points)",
            )
        own = rules.read_fields(bt, seen)
        radius = bt.number("radius_mm", positive=True) * MM if rules.has_radius else None
        blocks.append(
            Block(
                kind=kind,
                points=pts,
                joint=joint,
                before=before,
                after=after,
                radius=radius,
                **own,
            )
        )
    for prev, nxt in zip(blocks[:-1], blocks[1:], strict=True):
        if prev.points[-1] != nxt.points[0]:
            raise DataFileError(
                path,
                f"blocks do not join: one ends at '{prev.points[-1]}', the next starts at "
                f"'{nxt.points[0]}'",
            )
    pattern = root.str("pattern")
    actual = "".join(b.kind for b in blocks)
    if pattern != actual:
        raise DataFileError(
            path, f"key 'pattern': '{pattern}' does not match the blocks ('{actual}')"
        )
    pcsa_t = root.table("pcsa_cm2")
    src_t = root.table("pcsa_source")
    pcsa = {s: pcsa_t.number(s, positive=True) * CM2 for s in TENDON_PCSA_SETS}
    pcsa_source = {s: src_t.str(s) for s in TENDON_PCSA_SETS}
    add_capacity_pcsa(name, pcsa, pcsa_source)
    try:
        return Tendon(
            name=name,
            pattern=pattern,
            points=tuple(points),
            blocks=tuple(blocks),
            pcsa=pcsa,
            pcsa_source=pcsa_source,
            description=root.str("description", default=""),
            pattern_note=root.str("pattern_note", default=""),
            path=str(path),
        )
    except InvalidValue as exc:
        raise DataFileError(path, str(exc)) from None


def load_tendons(
    directory: str | Path | None = None, names: Iterable[str] | None = None
) -> tuple[Tendon, ...]:
    """Load the tendons of a directory (default: the shipped nine), in file-name order or in
    the order of ``names``."""
    if names is None:
        # The paper's muscles in the paper's order, then any others by name.
        names = sorted(
            available("tendons", directory),
            key=lambda n: (MUSCLE_NAMES.index(n) if n in MUSCLE_NAMES else len(MUSCLE_NAMES), n),
        )
    names = list(names)
    if not names:
        raise DataFileError(directory or data_dir("tendons"), "no tendon files (*.toml)")
    return tuple(load_tendon(n, directory) for n in names)
