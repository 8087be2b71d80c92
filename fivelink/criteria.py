r"""Optimization criteria as objects: what the muscle forces minimize.

Quadratic criteria give the weights h of :math:`\sum_i h_i f_i^2` (f in N), the form the exact
kernel and every QP backend take: the paper's squared stress :math:`\sum (f_i/A_i)^2` (A in
cm^2, h = 1/A^2) and squared force. The others are one class each too: a power p of stress,
:math:`\sum (f_i/A_i)^p` (Crowninshield & Brand 1981 proposed p = 3), solved by IPOPT; and
min-max stress (minimize the largest :math:`f_i/A_i`, a linear program), made unique by the
squared-stress optimum among the forces that reach that smallest largest stress. Every
answer is checked (residual, bounds, optimality). Names: ``CRITERIA`` and ``power:P``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .exceptions import InvalidValue, UnknownName


@dataclass(frozen=True)
class SquaredStress:
    """Sum of squared muscle stress (the paper's criterion)."""

    name: str = "squared-stress"
    description: str = "sum of squared stress sum (f_i / PCSA_i)^2 (the paper's)"
    unit: str = "(N/cm^2)^2"
    quadratic: bool = True

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """h_i [cm^-4] of sum h_i f_i^2."""
        return 1.0 / np.asarray(pcsa_cm2, dtype=float) ** 2

    def value(self, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
        return float(np.sum(self.weights(pcsa_cm2) * np.asarray(forces) ** 2))


@dataclass(frozen=True)
class SquaredForce:
    """Sum of squared muscle force (ignores muscle size; a common baseline)."""

    name: str = "squared-force"
    description: str = "sum of squared force sum f_i^2"
    unit: str = "N^2"
    quadratic: bool = True

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """h_i = 1 [dimensionless] of sum h_i f_i^2."""
        return np.ones(len(pcsa_cm2))

    def value(self, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
        return float(np.sum(np.asarray(forces) ** 2))


@dataclass(frozen=True)
class PowerStress:
    """Sum of stress to a power p > 1 (p = 3: cubed stress, Crowninshield & Brand 1981)."""

    power: float = 3.0
    quadratic: bool = False

    def __post_init__(self) -> None:
        if not (np.isfinite(self.power) and 1.0 < self.power <= 10.0):
            raise InvalidValue(f"criterion power must be in (1, 10], got {self.power:g}")

    @property
    def name(self) -> str:
        return "cubed-stress" if self.power == 3.0 else f"power:{self.power:g}"

    @property
    def description(self) -> str:
        return f"sum of stress to the power {self.power:g}, sum (f_i / PCSA_i)^{self.power:g}"

    @property
    def unit(self) -> str:
        return f"(N/cm^2)^{self.power:g}"

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """Squared-stress weights [cm^-4]: the QP whose optimum starts the search."""
        return SquaredStress().weights(pcsa_cm2)

    def value(self, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
        return float(np.sum((np.asarray(forces) / np.asarray(pcsa_cm2)) ** self.power))

    def gradient(self, forces: np.ndarray, pcsa_cm2: np.ndarray) -> np.ndarray:
        """d value / d f [per N]."""
        a = np.asarray(pcsa_cm2, dtype=float)
        return self.power * (np.asarray(forces) / a) ** (self.power - 1) / a


@dataclass(frozen=True)
class MinMaxStress:
    """Minimize the largest muscle stress; among the forces that reach it, the squared-stress
    optimum (its ``weights``), so the answer is unique."""

    name: str = "min-max-stress"
    description: str = "the largest stress max f_i / PCSA_i, then squared stress to break ties"
    unit: str = "N/cm^2"
    quadratic: bool = False

    def weights(self, pcsa_cm2: np.ndarray) -> np.ndarray:
        """The secondary criterion's weights (squared stress) [cm^-4]."""
        return SquaredStress().weights(pcsa_cm2)

    def value(self, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
        return float(np.max(np.asarray(forces) / np.asarray(pcsa_cm2), initial=0.0))


Criterion = SquaredStress | SquaredForce | PowerStress | MinMaxStress

#: Criteria by name; the first is the default (the paper's). ``power:P`` gives any power.
CRITERIA: dict[str, Criterion] = {
    c.name: c for c in (SquaredStress(), PowerStress(3.0), MinMaxStress(), SquaredForce())
}
#: Earlier names, still accepted.
ALIASES = {"stress2": "squared-stress", "force2": "squared-force"}
DEFAULT_CRITERION = "squared-stress"


def get_criterion(name: str | Criterion) -> Criterion:
    """A criterion object from its name (``power:P`` for sum of stress^P; objects pass)."""
    if not isinstance(name, str):
        return name
    name = ALIASES.get(name, name)
    if name.startswith("power:"):
        try:
            power = float(name.partition(":")[2])
        except ValueError:
            raise InvalidValue(f"criterion '{name}': expected power:P with a number P") from None
        return PowerStress(power)
    if name not in CRITERIA:
        raise UnknownName("criterion", name, [*CRITERIA, "power:P"])
    return CRITERIA[name]


def objective(criterion: Criterion, forces: np.ndarray, pcsa_cm2: np.ndarray) -> float:
    """The criterion's value [criterion.unit] at ``forces`` [N]."""
    return criterion.value(forces, pcsa_cm2)
