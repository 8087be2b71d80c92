"""The CMC1 model's what-ifs: the registries of its settings (cmc.toml's keys and the ``fivelink
cmc`` options ``--muscle-anchor``, ``--muscle-floor``, ``--surfaces``, ``--muscle-strain``,
``--ligament-prestrain``; ``--trapezium-convex`` is the saddle's,
:data:`fivelink.cmc.saddle.CONVEX_ALONG`), their check before a build and the settings record
every JSON output carries. The paper's model is each registry's first entry and a prestrain of
0; :func:`fivelink.cmc.model.build_cmc_model` builds the others."""

from __future__ import annotations

import math

from ..exceptions import InvalidValue
from .saddle import CONVEX_ALONG

#: Where each muscle element's ends sit (cmc.toml ``[muscles] anchor``, ``--muscle-anchor``).
MUSCLE_ANCHORS = {
    "paper": "the paper's element: from an MC1 point near the joint to a trapezoidal attachment "
    "point, both on the tendon's line across the CMC, ``reach_mm`` either side of the line's "
    "point nearest the joint centre (the trapezium cartilage's centroid), or at the tendon's "
    "own point where that is nearer: the tendon's line of action at the reference",
    "tendon": "a what-if: the tendon path's last trapezium-side point (a pulley, retinaculum "
    "or origin) to its first point carried by the MC1 (fivelink's tendon segment)",
    "joint": "a what-if: the tendon segment with its fixed end moved along the line to its "
    "point nearest the joint centre (the moving end stays at the tendon's point)",
}
#: Eq. 12's lower bound of a muscle element's force (cmc.toml ``[muscles] eq12_floor``,
#: ``--muscle-floor``): the fraction of F_max, or the passive law's force at zero strain.
MUSCLE_FLOORS = {
    "numerical": "0.1 % of F_max: a muscle's passive force is positive at any length (eq. 8), "
    "nothing more",
    "rest": "a what-if: the passive law's force at zero strain (6.5 % of F_max, eq. 9): no "
    "muscle starts shorter than its rest length, so that one strain (the paper's) starts at "
    "or beyond the active law's optimum",
}
#: The articular surfaces (cmc.toml ``[contact] surfaces``, ``--surfaces``).
SURFACES = {
    "saddle": "a saddle on a saddle from published principal radii and cartilage thicknesses, "
    "placed on the bones' articular patches (:mod:`fivelink.cmc.saddle`), the layers "
    "overlapping at the reference as the in vivo joint space says",
    "bones": "a what-if: the bones' articular patches dilated by a uniform cartilage layer "
    "(the paper's construction on its MRI bones; on the myo-sim bones two domes that barely "
    "touch)",
}
#: The readings of eq. 5's and eq. 8's strain (cmc.toml ``[muscles] strain``,
#: ``--muscle-strain``).
MUSCLE_STRAINS = {
    "one": "the paper's single epsilon: both from eq. 12's rest length",
    "two": "active from the reference length, passive from eq. 12's rest length (cmc.toml's "
    "default)",
}

#: Eq. 12's "numerical" muscle floor, per F_max (:data:`MUSCLE_FLOORS`).
NUMERICAL_FLOOR = 1e-3

#: The largest ligament prestrain accepted (the quadratic law of eq. 4 is the toe region;
#: ligaments fail at strains of the order of 0.1-0.2).
MAX_PRESTRAIN = 0.3


def check_what_ifs(
    *,
    ligament_prestrain: float | None = None,
    muscle_anchor: str | None = None,
    surfaces: str | None = None,
    muscle_strain: str | None = None,
    trapezium_convex: str | None = None,
    muscle_floor: str | None = None,
) -> None:
    """An :class:`InvalidValue` naming the first setting that is not one of its registry's
    (None: the geometry's or cmc.toml's, checked where it is read)."""
    for value, choices, what in (
        (muscle_floor, MUSCLE_FLOORS, "muscle floor"),
        (trapezium_convex, CONVEX_ALONG, "trapezium convexity"),
        (muscle_anchor, MUSCLE_ANCHORS, "muscle anchor"),
        (muscle_strain, MUSCLE_STRAINS, "muscle strain reading"),
        (surfaces, SURFACES, "CMC surfaces"),
    ):
        if value is not None and value not in choices:
            raise InvalidValue(f"unknown {what} {value!r}; valid: {', '.join(choices)}")
    if ligament_prestrain is not None and not (
        math.isfinite(ligament_prestrain) and 0.0 <= ligament_prestrain <= MAX_PRESTRAIN
    ):
        raise InvalidValue(
            f"the ligament prestrain must be 0 to {MAX_PRESTRAIN:g} (a strain, 0 = the "
            f"paper's), got {ligament_prestrain}"
        )


def floor_share(rule: str, passive_at_zero: float) -> float:
    """Eq. 12's lower bound of a muscle element's force per F_max under ``rule``
    (:data:`MUSCLE_FLOORS`); ``passive_at_zero``: the passive law's force at zero strain per
    F_max (cmc.toml ``[muscles] passive_at_zero``)."""
    return passive_at_zero if rule == "rest" else NUMERICAL_FLOOR


def settings(model) -> dict:
    """The model's settings that have what-ifs, for every JSON output (the default model:
    prestrain 0, the paper's muscle elements, the saddle surfaces, two strains, eq. 12's
    numerical muscle floor, the trapezium convex along flexion-extension)."""
    return {
        "ligament_prestrain": model.lig_prestrain,
        "muscle_anchor": model.muscle_anchor,
        "surfaces": model.surfaces,
        "muscle_strain": model.muscle_strain,
        "muscle_floor": model.muscle_floor_rule,
        "trapezium_convex": None if model.saddle is None else model.saddle.spec.trapezium_convex,
    }
