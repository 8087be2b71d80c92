"""Matplotlib figures: moment arms against joint angle, and muscle forces per posture.

matplotlib is imported lazily (Agg backend when no display), so the CLI stays fast.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..paths import PathModel, moment_arms_batch
from ..spec import JOINT_NAMES
from ..study import Outcome
from ..units import DEG, MM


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


def sweep_angle(dof: str) -> str:
    """The posture angle a DOF's panel is swept over: a hinge's own angle; for the three
    moment axes of a spherical CMC, the CMC flexion angle."""
    return dof if dof in JOINT_NAMES else JOINT_NAMES[0]


def moment_arm_curves(pm: PathModel, base_q: np.ndarray, n: int = 121):
    """For each equilibrium DOF of the model (``pm.thumb.dof_names``): the angle swept
    (:func:`sweep_angle`), its values [deg] across its range (others at ``base_q``), and the
    moment arms [mm] of every muscle about that DOF, shape (n, m)."""
    skel = pm.thumb.skeleton
    out = {}
    for k, dof in enumerate(pm.thumb.dof_names):
        angle = sweep_angle(dof)
        j = JOINT_NAMES.index(angle)
        grid = np.linspace(skel.lower[j], skel.upper[j], n)
        qs = np.tile(base_q, (n, 1))
        qs[:, j] = grid
        _, arms = moment_arms_batch(pm, qs)
        out[dof] = (angle, grid / DEG, arms[:, :, k] / MM)
    return out


def plot_moment_arms(
    pm: PathModel, muscles: Sequence[str] | None = None, base_q: np.ndarray | None = None, path=None
):
    """One panel per equilibrium DOF: moment arm [mm] about it against the swept angle [deg]."""
    plt = pyplot()
    base_q = np.zeros(len(JOINT_NAMES)) if base_q is None else base_q
    names = list(muscles) if muscles else list(pm.names)
    curves = moment_arm_curves(pm, base_q)
    dofs = pm.thumb.dof_names
    fig, axes = plt.subplots(1, len(dofs), figsize=(3.6 * len(dofs), 4), sharey=True)
    blocks = {t.name: t.pattern for t in pm.tendons}
    for ax, dof in zip(axes, dofs, strict=True):
        angle, angles, arms = curves[dof]
        for m in names:
            ax.plot(angles, arms[:, pm.names.index(m)], label=f"{m} ({blocks[m]})")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xlabel(f"{angle} angle [deg]")
        ax.set_title(f"about {dof}")
    axes[0].set_ylabel("moment arm [mm] (+ flexes / abducts)")
    axes[-1].legend(fontsize=8, loc="center left", bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_forces(results: Mapping[str, Outcome], path=None, stress: bool = False):
    """Grouped bars: muscle force [N] (or stress [N/cm^2]) per posture (posture -> outcome)."""
    from .export import muscle_table

    plt = pyplot()
    solved = {n: r for n, r in results.items() if r.ok}
    pm = next(iter(results.values())).paths
    fig, ax = plt.subplots(figsize=(10, 4))
    width = 0.8 / max(len(solved), 1)
    x = np.arange(len(pm.names))
    for k, (name, res) in enumerate(solved.items()):
        table = muscle_table(res)
        values = [table[m][1 if stress else 0] for m in pm.names]
        ax.bar(x + (k - (len(solved) - 1) / 2) * width, values, width, label=name)
    first = next(iter(results.values()))
    ok = next((r for r in results.values() if r.ok), None)
    removed = set(ok.solved().problem.removed) if ok is not None else set()
    ax.set_xticks(x, [f"{m}\n(paralysed)" if m in removed else m for m in pm.names])
    ax.set_xlabel("muscle")
    ax.set_ylabel("stress [N/cm^2]" if stress else "force [N]")
    title = f"muscle {'stress' if stress else 'force'}, {first.load_n:g} N load, {first.scenario}"
    missing = [n for n, r in results.items() if not r.ok]
    if missing:
        title += f"\nnot balanceable: {', '.join(missing)}"
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
