"""Frozen data objects of the what-if and reference data: nerve palsies, tendon transfers and
the paper's published values. Part of :mod:`fivelink.spec` (importable from there), in a
module of their own so that a command that uses none of them does not create their classes
(a frozen dataclass costs about 1 ms to create).

All quantities are SI (m^2); ``io`` converts from the files' cm^2.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # annotation only: fivelink.spec gives these classes on first use
    from .spec import ControlPoint


@dataclass(frozen=True)
class Palsy:
    """Paralysed muscles (``remove``) and weakened ones (``pcsa_scale``: kept fraction)."""

    name: str
    description: str
    remove: tuple[str, ...]
    pcsa_scale: Mapping[str, float]
    source: str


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


@dataclass(frozen=True)
class PaperValues:
    """The paper's published numbers (at ``load_n``, 10 N): Tables 1-3, claims, EMG."""

    load_n: float
    postures: tuple[str, ...]
    muscle_forces: Mapping[str, tuple[float, ...]]
    joint_forces: Mapping[str, tuple[float, ...]]
    cmc_moments: tuple[float, ...]
    cmc_ratio: tuple[float, float]
    emg: Mapping[str, tuple[str, ...]]
    source: str
