"""The tolerances every solve path shares (Solution.check, the general backends, the
batch fallback and the NumPy kernel; ``fl_kernel.c`` reads the same numbers from the
``fl_config.h`` that :mod:`fivelink.kernel.config` writes from this module)."""

from __future__ import annotations

import numpy as np

#: Largest equilibrium residual allowed per hinge [N·mm] for sums of moments up to
#: 1000 N·mm; proportionally more for larger ones (round-off grows with them).
RESIDUAL_TOL_NMM = 1e-9
#: NNLS residual below which a load counts as balanced [N·mm], relative to max(1, |d|/1000).
FEASIBILITY_TOL_NMM = 1e-7
#: Sums of moments [N·mm] above which both tolerances grow in proportion.
TOLERANCE_SCALE_NMM = 1e3
#: Angles this far outside a joint's range [rad] still count as inside (round-off): the rule
#: of ``fivelink.model.check_q`` and of the kernels' range checks.
RANGE_SLACK = 1e-12


def residual_tolerance(R: np.ndarray, x: np.ndarray, d: np.ndarray) -> float:  # noqa: N803
    """Allowed max |R x - d| [N·mm] (R [mm], x [N], d [N·mm])."""
    moments = float(np.max(np.abs(R) @ np.abs(x) + np.abs(d), initial=0.0))
    return RESIDUAL_TOL_NMM * max(1.0, moments / TOLERANCE_SCALE_NMM)


def feasibility_tolerance(d: np.ndarray) -> float:
    """Residual [N·mm] below which non-negative least squares calls a load balanced."""
    return FEASIBILITY_TOL_NMM * max(
        1.0, float(np.max(np.abs(d), initial=0.0)) / TOLERANCE_SCALE_NMM
    )
