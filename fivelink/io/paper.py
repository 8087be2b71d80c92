"""The paper's published values (``fivelink/data/paper.toml``), validated like every data file."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..spec import SURFACE_NAMES
from .toml import Table, read_toml

if TYPE_CHECKING:  # made by the reader below, on first use
    from ..spec_whatif import PaperValues

PAPER_FILE = Path(__file__).resolve().parent.parent / "data" / "paper.toml"


def _row(t: Table, key: str, n: int) -> tuple[float, ...]:
    """One value per posture (finite numbers)."""
    return tuple(float(v) for v in t.vector(key, n))


def load_paper(path: Path = PAPER_FILE) -> PaperValues:
    """Read the paper's Tables 1-3, claims and the EMG recruitment it cites."""
    from ..spec_whatif import PaperValues

    root = Table(path, read_toml(path))
    postures = root.str_list("postures")
    n = len(postures)
    mf = root.table("muscle_forces_N")
    jf = root.table("joint_forces_N")
    emg_t = root.table("emg_cooney")
    lo, hi = root.table("claims").vector("cmc_force_ratio", 2)
    return PaperValues(
        load_n=root.number("load_N", positive=True),
        postures=postures,
        muscle_forces={m: _row(mf, m, n) for m in mf.data},
        joint_forces={s: _row(jf, s, n) for s in SURFACE_NAMES},
        cmc_moments=_row(root.table("joint_moments_Nmm"), "cmc", n),
        cmc_ratio=(float(lo), float(hi)),
        emg={p: emg_t.str_list(p) for p in emg_t.data if p != "source"},
        source=root.str("source"),
    )
