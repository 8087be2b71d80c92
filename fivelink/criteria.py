r"""Optimization criteria as objects: each turns a problem's PCSAs into the quadratic
objective the backends minimize, :math:`\sum_i h_i f_i^2` with :math:`f` in N, so the
backends are written once for that general form and a new criterion is one class.

The paper's criterion is the sum of squared muscle stress, :math:`\sum (f_i / A_i)^2`
(A in cm^2, so h = 1/A^2 in cm^-4). Registered criteria (``CRITERIA``) feed the CLI's
``--criterion`` choices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import UnknownName


@dataclass(frozen=True)
class SquaredStress:
    """Sum of squared muscle stress (the paper's criterion; Crowninshield & Brand 1981 use
    the same family with other powers)."""

    name: str = "stress2"
    description: str = "sum of squared stress sum (f_i / PCSA_i)^2"
    unit: str = "(N/cm^2)^2"

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """h_i [cm^-4] of sum h_i f_i^2."""
        return 1.0 / np.asarray(pcsa_cm2, dtype=float) ** 2


@dataclass(frozen=True)
class SquaredForce:
    """Sum of squared muscle force (ignores muscle size; a common baseline)."""

    name: str = "force2"
    description: str = "sum of squared force sum f_i^2"
    unit: str = "N^2"

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """h_i = 1 [dimensionless] of sum h_i f_i^2."""
        return np.ones(len(pcsa_cm2))


Criterion = SquaredStress | SquaredForce

#: Criteria by name; the first is the default (the paper's).
CRITERIA: dict[str, Criterion] = {c.name: c for c in (SquaredStress(), SquaredForce())}
DEFAULT_CRITERION = "stress2"


def get_criterion(name: str | Criterion) -> Criterion:
    """A criterion object from its name (objects pass through)."""
    if not isinstance(name, str):
        return name
    if name not in CRITERIA:
        raise UnknownName("criterion", name, CRITERIA)
    return CRITERIA[name]


def objective(criterion: Criterion, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
    """The criterion's value sum h_i f_i^2 [criterion.unit] at ``forces`` [N]."""
    return float(np.sum(criterion.weights(pcsa_cm2) * np.asarray(forces) ** 2))
