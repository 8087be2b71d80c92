r"""Ligaments as tension-only springs along their line (or wrapped path): slack below the rest
length :math:`l_0`, quadratic above (paper 000 eq. 4; Blankevoort's toe region as paper 002
uses it): :math:`F = k (l - l_0)^2` for :math:`l > l_0`, 0 otherwise."""

from __future__ import annotations

import numpy as np


def quadratic_ligament(length: np.ndarray | float, rest: np.ndarray | float, k: np.ndarray | float):
    """Tension [N] of ligaments of ``length`` and ``rest`` length [m], stiffness k [N/m^2]."""
    stretch = np.maximum(np.asarray(length, dtype=float) - rest, 0.0)
    return np.asarray(k) * stretch**2
