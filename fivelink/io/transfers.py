"""Tendon-transfer files (``transfers/<name>.toml``): a donor unit, its PCSA and pulley
points, and the recipient whose path it takes over."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from ..blocks import BLOCK_KINDS
from ..exceptions import DataFileError, UnknownName
from ..spec import BODY_NAMES, TENDON_PCSA_SETS, Block, ControlPoint, Tendon
from ..units import CM2, MM
from .capacity import add_capacity_pcsa
from .datakeys import TRANSFER
from .toml import Table, available, check_keys, read_toml, resolve

if TYPE_CHECKING:  # made by the reader below, on first use
    from ..spec_whatif import Transfer


def load_transfer(path, tendons: Sequence[Tendon]) -> Transfer:
    """Read a transfer file, or a shipped one by name (``transfers/<name>.toml``); errors
    name the file and key."""
    from ..spec_whatif import Transfer

    path = Path(path)
    if not path.suffix and not path.exists():
        shipped = available("transfers")
        if str(path) not in shipped:  # neither a file nor a shipped transfer's name
            raise UnknownName("transfer", str(path), shipped)
        path = resolve("transfers", str(path))
    raw = read_toml(path)
    check_keys(raw, TRANSFER, path)
    root = Table(path, raw)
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
        pcsa = {s: pt.number(s, positive=True) * CM2 for s in TENDON_PCSA_SETS}
        pcsa_source = donor_t.str("pcsa_source")
        add_capacity_pcsa(donor, pcsa, {})
        if donor_t.has("force_N"):  # the donor's force in force-based capacity sets [N]
            from .capacity import capacity_sets

            ft = donor_t.table("force_N")
            sets = {n: c for n, c in capacity_sets().items() if c.kind == "force"}
            for key in ft.data:
                if key not in sets:
                    raise ft.fail(key, f"not a force-based capacity set (valid: {', '.join(sets)})")
                pcsa[key] = ft.number(key, positive=True) / sets[key].specific_tension * CM2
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
                position=pt.point_mm("position_mm") * MM,
                source=pt.str("source"),
            )
        )
    clash = {p.name for p in points} & {p.name for p in rec.points}
    if clash:
        raise DataFileError(
            path, f"key 'points': names {sorted(clash)} are already control points of {recipient}"
        )
    recipient_tail(rec, join_at, path)  # validates that the join point can start a tail
    return Transfer(
        name=root.name_of_file(),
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


def recipient_tail(rec: Tendon, join_at: str, path) -> list[Block]:
    """The recipient's blocks distal of ``join_at`` (a block containing it inside is cut
    there when its kind can be: :attr:`fivelink.blocks.BlockKind.rest_from`, an A polyline)."""
    tail, started = [], False
    for b in rec.blocks:
        if started:
            tail.append(b)
        elif join_at in b.points:
            k = b.points.index(join_at)
            rest_from = BLOCK_KINDS[b.kind].rest_from
            if k == len(b.points) - 1:
                started = True  # the join point ends this block; the next ones follow
            elif k == 0:
                tail.append(b)
                started = True
            elif rest_from is not None:
                tail.append(rest_from(b, k))
                started = True
            else:
                raise DataFileError(
                    path,
                    f"key 'route.join_at': '{join_at}' lies inside a {b.kind} block of {rec.name}",
                )
    if not started:
        raise DataFileError(path, f"key 'route.join_at': '{join_at}' is not on {rec.name}'s path")
    return tail
