r"""The force variables of the stress problem, built once for every solve path.

:class:`ForceSettings` says how the muscle forces are found (capacity set, criterion, optional
stress cap, paralysed muscles, partly paralysed ones) and is validated once, when it is made;
:meth:`ForceModel.of` turns it and a model into what both the QP of
:func:`~fivelink.problem.build_problem` and the C batch of
:func:`~fivelink.batch.posture_solver` need: which muscles may carry force, their PCSA, the
criterion's weights h of :math:`\sum h_i f_i^2` and the upper bounds [N]. The scaled QP
(:class:`ScaledQP`) is a :class:`~fivelink.kernel.posture_map.Equilibrium` plus these.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from .criteria import DEFAULT_CRITERION, Criterion, get_criterion
from .exceptions import InvalidValue, UnknownName
from .io.capacity import missing_capacity
from .spec import PCSA_SETS
from .units import CM2, N_PER_CM2

if TYPE_CHECKING:
    from .paths import PathModel


#: Force settings whose per-model records (force variables, problem columns) a compiled model
#: keeps at most; more distinct settings (a sweep) start the caches again.
SETTINGS_CACHED = 256


@dataclass(frozen=True)
class ScaledQP:
    """``min sum h_i x_i^2  s.t.  R x = d, 0 <= x <= ub``, x [N], R [mm], d [N·mm]; h from the
    criterion (squared stress: 1/PCSA^2 [cm^-4])."""

    R: np.ndarray  # (n_dof, m) [mm]
    d: np.ndarray  # (n_dof,) [N·mm], = -tau
    h: np.ndarray  # (m,) criterion weights
    ub: np.ndarray  # (m,) [N], inf where unbounded


def check_pcsa_scale(
    pcsa_scale: Mapping[str, float] | None, names: Sequence[str] | None = None
) -> dict[str, float]:
    """Muscle -> kept fraction of its PCSA, each a number in (0, 1] (0 would be a paralysed
    muscle: ``without``; above 1 is no impairment) and, given ``names``, one of them."""
    out = {}
    for name, frac in dict(pcsa_scale or {}).items():
        if names is not None and name not in names:
            raise UnknownName("muscle", name, names)
        try:
            value = float(frac)
        except (TypeError, ValueError):
            value = float("nan")
        if not (0.0 < value <= 1.0):  # also NaN
            raise InvalidValue(
                f"PCSA scale of {name} must be a kept fraction in (0, 1] (a paralysed muscle: "
                f"without=), got {frac!r}"
            )
        out[name] = value
    return out


def check_sigma_max(sigma_max):
    """None, or a positive finite stress cap [N/cm^2] (returned as given)."""
    if sigma_max is None:
        return None
    try:
        value = float(sigma_max)
    except (TypeError, ValueError):
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise InvalidValue(f"sigma_max must be a positive number of N/cm^2, got {sigma_max}")
    return sigma_max


@dataclass(frozen=True)
class ForceSettings:
    """How the muscle forces are found; validated once, here (names against a model in
    :meth:`ForceModel.of`).

    Attributes:
        pcsa_set: The capacity set, one of ``PCSA_SETS`` (its PCSA weights the criterion).
        criterion: A name of ``fivelink.criteria.CRITERIA`` (or ``power:P``) or a criterion
            object; stored as the object.
        sigma_max: Optional maximum muscle stress [N/cm^2]: f_i <= sigma_max * PCSA_i.
        without: Muscles that produce no force.
        pcsa_scale: Muscle -> kept fraction of its PCSA in (0, 1].
    """

    pcsa_set: str = PCSA_SETS[0]
    criterion: str | Criterion = DEFAULT_CRITERION
    sigma_max: float | None = None
    without: tuple[str, ...] = ()
    pcsa_scale: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.pcsa_set not in PCSA_SETS:
            raise UnknownName("capacity set", self.pcsa_set, PCSA_SETS)
        object.__setattr__(self, "criterion", get_criterion(self.criterion))
        object.__setattr__(self, "sigma_max", check_sigma_max(self.sigma_max))
        if isinstance(self.without, str):
            raise InvalidValue(f"without must be a sequence of muscle names, got {self.without!r}")
        object.__setattr__(self, "without", tuple(self.without))
        object.__setattr__(self, "pcsa_scale", check_pcsa_scale(self.pcsa_scale))

    @property
    def crit(self) -> Criterion:
        """The criterion object."""
        return self.criterion  # type: ignore[return-value]

    def key(self) -> tuple:
        """A hashable key of these settings (the criterion by its name, which names its
        parameters: ``power:2.5``)."""
        return self._key

    @cached_property
    def _key(self) -> tuple:
        return (
            self.pcsa_set,
            self.crit.name,
            self.sigma_max,
            self.without,
            tuple(sorted(self.pcsa_scale.items())),
        )

    def check_names(self, names: Sequence[str]) -> None:
        """Every muscle named in ``without`` and ``pcsa_scale`` is one of ``names``."""
        for name in (*self.without, *self.pcsa_scale):
            if name not in names:
                raise UnknownName("muscle", name, names)


def settings_of(settings: ForceSettings | None, **options) -> ForceSettings:
    """``settings``, or the settings of the separate keyword options of the older signatures
    (None: not given); both at once is an error."""
    given = {k: v for k, v in options.items() if v is not None}
    if settings is None:
        if "without" in given:
            given["without"] = tuple(given["without"])
        return ForceSettings(**given)
    if given:
        raise InvalidValue(
            "give the force settings once: settings= or the separate options "
            f"({', '.join(sorted(given))}), not both"
        )
    return settings


def check_weights(crit: Criterion, pcsa_m2: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """The criterion's weights of PCSA values [m^2]; every one must be a finite number (a PCSA
    scaled so small that 1/PCSA^2 overflows is no muscle: remove it with ``without``)."""
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        h = crit.weights(np.asarray(pcsa_m2, dtype=float) / CM2)
    bad = sorted({names[j] for j in np.argwhere(~np.isfinite(np.atleast_2d(h)))[:, -1]})
    if bad:
        raise InvalidValue(
            f"the {crit.name} weights of {', '.join(bad)} are not finite (PCSA times its scale "
            "too small: a paralysed muscle is without=)"
        )
    return h


def _rows(value, width: int, what: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape[-1:] != (width,) or a.ndim > 2:
        raise InvalidValue(f"{what} must have shape ({width},) or (N, {width}), got {a.shape}")
    return a


class ForceModel(NamedTuple):
    """The force variables of one model under one :class:`ForceSettings`, column order
    ``paths.names`` (per sample (N, m) when made from per-sample PCSAs).

    Attributes:
        keep: Muscles that may carry force (m,) (False: in ``without``).
        pcsa: PCSA times its kept fraction (m,) or (N, m) [m^2].
        h: The criterion's weights of sum h_i f_i^2 (m,) or (N, m) (1 for removed muscles
            whose weight is not finite: they carry no force).
        ub: Upper force bounds [N]: inf where uncapped, 0 for removed muscles.
    """

    keep: np.ndarray
    pcsa: np.ndarray
    h: np.ndarray
    ub: np.ndarray

    @classmethod
    def of(
        cls, paths: PathModel, settings: ForceSettings, pcsa: np.ndarray | None = None
    ) -> ForceModel:
        """The force variables of ``paths`` under ``settings`` (``pcsa`` (m,) or (N, m)
        [m^2] replaces the capacity set's values, e.g. Monte Carlo samples). Without
        ``pcsa`` they are made once per model and settings and shared (read-only arrays)."""
        if pcsa is not None:
            return cls._build(paths, settings, pcsa)
        key = settings.key()
        cache = paths._force_models
        hit = cache.get(key)
        if hit is None:
            hit = cls._build(paths, settings, None)
            for a in hit:
                a.flags.writeable = False
            if len(cache) >= SETTINGS_CACHED:  # a sweep over many settings: start again
                cache.clear()
            cache[key] = hit
        return hit

    @classmethod
    def _build(cls, paths: PathModel, settings: ForceSettings, pcsa) -> ForceModel:
        names = paths.names
        settings.check_names(names)
        removed = set(settings.without)
        keep = np.array([n not in removed for n in names], dtype=bool)
        if pcsa is None:
            missing_capacity(settings.pcsa_set, [t for t in paths.tendons if t.name not in removed])
            area = np.array([t.pcsa.get(settings.pcsa_set, math.nan) for t in paths.tendons])
            area = np.where(keep, area, np.where(np.isfinite(area) & (area > 0), area, 1.0))
        else:
            area = _rows(pcsa, len(names), "pcsa")
            if not np.all(np.isfinite(area) & (area > 0)):
                raise InvalidValue("PCSA values must be positive and finite [m^2]")
        area = area * np.array([settings.pcsa_scale.get(n, 1.0) for n in names])
        crit = settings.crit
        check_weights(crit, area[..., keep], [n for n, k in zip(names, keep, strict=True) if k])
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
            h = crit.weights(area / CM2)
        h = np.where(keep | np.isfinite(h), h, 1.0)  # a removed muscle carries no force
        if settings.sigma_max is None:
            ub = np.full(area.shape, np.inf)
        else:
            ub = settings.sigma_max * N_PER_CM2 * area
        ub = np.where(keep, ub, 0.0)
        return cls(keep, area, h, ub)

    def qp(self, R: np.ndarray, d: np.ndarray) -> ScaledQP:  # noqa: N803
        """The scaled QP of the muscles that may carry force at the equilibrium R [mm], d
        [N·mm] (one posture)."""
        k = self.keep
        return ScaledQP(R=R[:, k], d=d, h=self.h[k], ub=self.ub[k])


__all__ = [
    "ForceModel",
    "ForceSettings",
    "ScaledQP",
    "check_pcsa_scale",
    "check_sigma_max",
    "check_weights",
    "settings_of",
]
