"""Matplotlib figures: moment arms against joint angle, and muscle forces per posture.

matplotlib is imported lazily (Agg backend when no display), so the CLI stays fast.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .paths import PathModel, moment_arms_batch
from .spec import JOINT_NAMES
from .units import DEG, MM


def pyplot():
    """matplotlib.pyplot, on the Agg backend unless an inline backend is active."""
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
        try:
            matplotlib.use("Agg")
        except Exception:  # noqa: BLE001 - a backend already in use is fine
            pass
    import matplotlib.pyplot as plt

    return plt


def moment_arm_curves(pm: PathModel, base_q: np.ndarray, n: int = 121):
    """For each hinge j: angles [deg] across its range (others at ``base_q``) and the
    moment arms [mm] of every muscle about j, shape (n, m)."""
    skel = pm.thumb.skeleton
    out = {}
    for j, name in enumerate(JOINT_NAMES):
        grid = np.linspace(skel.lower[j], skel.upper[j], n)
        qs = np.tile(base_q, (n, 1))
        qs[:, j] = grid
        _, arms = moment_arms_batch(pm, qs)
        out[name] = (grid / DEG, arms[:, :, j] / MM)
    return out


def plot_moment_arms(
    pm: PathModel, muscles: Sequence[str] | None = None, base_q: np.ndarray | None = None, path=None
):
    """Five panels (one per hinge): moment arm [mm] against that hinge's angle [deg]."""
    plt = pyplot()
    base_q = np.zeros(len(JOINT_NAMES)) if base_q is None else base_q
    names = list(muscles) if muscles else list(pm.names)
    curves = moment_arm_curves(pm, base_q)
    fig, axes = plt.subplots(1, 5, figsize=(18, 4), sharey=True)
    blocks = {t.name: t.pattern for t in pm.tendons}
    for ax, joint in zip(axes, JOINT_NAMES, strict=True):
        angles, arms = curves[joint]
        for m in names:
            ax.plot(angles, arms[:, pm.names.index(m)], label=f"{m} ({blocks[m]})")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(f"{joint} angle [deg]")
        ax.set_title(joint)
    axes[0].set_ylabel("moment arm [mm] (+ flexes / abducts)")
    axes[-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_forces(pm: PathModel, results: dict, path=None, stress: bool = False):
    """Grouped bars: muscle force [N] (or stress [N/cm^2]) per posture."""
    from .report import PostureResult, muscle_table

    plt = pyplot()
    solved = {n: r for n, r in results.items() if isinstance(r, PostureResult)}
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / max(len(solved), 1)
    x = np.arange(len(pm.names))
    for k, (name, res) in enumerate(solved.items()):
        table = muscle_table(pm, res.solution)
        values = [table[m][1 if stress else 0] for m in pm.names]
        ax.bar(x + (k - (len(solved) - 1) / 2) * width, values, width, label=name)
    ax.set_xticks(x, pm.names)
    ax.set_xlabel("muscle")
    ax.set_ylabel("stress [N/cm^2]" if stress else "force [N]")
    load = next(iter(solved.values())).solution.problem.load_n if solved else 0.0
    ax.set_title(f"muscle {'stress' if stress else 'force'}, {load:g} N load")
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
