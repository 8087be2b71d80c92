"""The nerve-palsy presets (``fivelink/data/palsies.toml``), validated like every data file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..exceptions import UnknownName
from .toml import Table, read_toml

if TYPE_CHECKING:  # made by the reader below, on first use
    from ..spec_whatif import Palsy

PALSY_FILE = Path(__file__).resolve().parent.parent / "data" / "palsies.toml"


def palsies(path: Path = PALSY_FILE) -> dict[str, Palsy]:
    """The shipped presets: low-median, ulnar, radial (errors name the file and key)."""
    from ..spec_whatif import Palsy

    root = Table(path, read_toml(path))
    out = {}
    for name in root.data:
        t = root.table(name)
        scale = {}
        if t.has("pcsa_scale"):
            st = t.table("pcsa_scale")
            for muscle in st.data:
                frac = st.number(muscle, positive=True)
                if frac > 1.0:
                    raise st.fail(muscle, f"a kept PCSA fraction must be in (0, 1], got {frac:g}")
                scale[muscle] = frac
        out[name] = Palsy(
            name=name,
            description=t.str("description"),
            remove=t.str_list("remove"),
            pcsa_scale=scale,
            source=t.str("source"),
        )
    return out


def palsy(name: str) -> Palsy:
    """A preset by name."""
    table = palsies()
    if name not in table:
        raise UnknownName("palsy", name, table)
    return table[name]
