"""``make bench-mujoco``: MuJoCo against fivelink on fivelink's own MJCF export, in one run on
this machine: the time to evaluate the nine tendons' lengths and moment arms over the 1,001
frames of ``bench_opensim.py``'s trajectory, and the agreement (moment arms over the 54
postures of the OpenSim check, the resting balance of fivelink's optimum through
``mj_inverse`` in the four task postures).

    python benchmarks/bench_mujoco.py            # prints the table and the docs' paragraph
    python benchmarks/bench_mujoco.py --write    # also replaces the docs' block

MuJoCo runs in this process (its wheel shares one with casadi and pinocchio). The docs block
sits between '<!-- bench-mujoco -->' and '<!-- /bench-mujoco -->'."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

import fivelink as fl
from fivelink.export.mjcf import export_mjcf, exported_moment_arms
from fivelink.export.mujoco_eval import balance, tendon_geometry
from fivelink.kernel.engine import default_threads

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import blocks  # noqa: E402  (tools/blocks.py: the docs' generated blocks)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_opensim import trajectory  # noqa: E402  (the same 1,001 frames)
from timing import best_of_us  # noqa: E402  (benchmarks/timing.py)

POSTURES = ("key-pinch", "screwdriver", "tip-pinch", "wide-grasp")
LOAD_N = 10.0
REPEAT = 5  # timing: the best of this many passes over the frames


def _best(fn) -> float:
    """The best wall time of ``REPEAT`` single calls [s] (no warm-up call: the first of them
    is one)."""
    return best_of_us(fn, 1, rounds=REPEAT, warmup=0) * 1e-6


def timings(pm, m, d, qs) -> dict[str, float]:
    """Per frame [s]: MuJoCo (mj_kinematics, mj_comPos, mj_tendon: lengths and the sparse
    tendon Jacobian), fivelink's kernel batched and one call per frame."""

    def mujoco_loop():
        for q in qs:
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_tendon(m, d)

    def fivelink_batch():
        fl.paths.moment_arms_batch(pm, qs)

    def fivelink_single():
        for q in qs:
            fl.lengths_and_moment_arms(pm, q)

    geometry = pm.geometry(None)

    def kernel_single():
        for q in qs:
            pm.engine.evaluate(q, geometry)

    fivelink_batch()  # compiled and warm
    n = len(qs)
    return {
        "MuJoCo mj_kinematics + mj_comPos + mj_tendon": _best(mujoco_loop) / n,
        "fivelink kernel, batch": _best(fivelink_batch) / n,
        "fivelink kernel, one call per frame": _best(kernel_single) / n,
        "fivelink lengths_and_moment_arms, one call per frame": _best(fivelink_single) / n,
    }


def agreement(pm, exp, m, d) -> dict:
    """Largest moment-arm differences [mm] over the 54 postures and, in the four task
    postures, the balance residual [N·mm] of fivelink's optimum on its own model and on
    MuJoCo's moment arms."""
    from fivelink.problem import ScaledQP, build_problem
    from fivelink.solvers.exact import solve_exact

    skel = pm.thumb.skeleton
    rng = np.random.default_rng(11)
    qs = np.array(
        [fl.load_posture(n, skeleton=skel).q for n in POSTURES]
        + list(rng.uniform(skel.lower, skel.upper, (50, 5)))
    )
    theirs = np.array([tendon_geometry(m, d, q)[1] for q in qs])
    _, ours = fl.paths.moment_arms_batch(pm, qs)
    arm = {n: float(np.abs(theirs[:, i] - ours[:, i]).max() * 1e3) for i, n in enumerate(pm.names)}
    to_geometry = float(np.abs(theirs - exported_moment_arms(pm, exp, qs)).max() * 1e3)
    residual = {"own": 0.0, "mujoco_arms": 0.0}
    names = list(pm.names)
    for n in POSTURES:
        posture = fl.load_posture(n, skeleton=skel)
        sol = fl.run_posture(pm, posture, load_n=LOAD_N).solution
        own = np.zeros(len(names))
        for name, x in zip(sol.problem.muscles, sol.forces, strict=True):
            own[names.index(name)] = x
        problem = build_problem(pm, posture, load_n=LOAD_N)
        sc = problem.scaled()
        cols = [names.index(x) for x in problem.muscles]
        arms_mm = tendon_geometry(m, d, posture.q)[1] * 1e3
        x, _ = solve_exact(ScaledQP(arms_mm[cols].T, sc.d, sc.h, sc.ub))
        on_mj = np.zeros(len(names))
        on_mj[cols] = x
        for key, f in (("own", own), ("mujoco_arms", on_mj)):
            b = balance(m, d, posture.q, f, posture.load, LOAD_N)
            residual[key] = max(residual[key], float(np.abs(b.residual).max() * 1e3))
    return {"arm_mm": arm, "to_geometry_mm": to_geometry, "residual_nmm": residual}


def markdown(exp, t: dict[str, float], agree: dict, t_fit: float, t_export: float) -> str:
    arm = agree["arm_mm"]
    exact = max(arm[n] for n in exp.exact)
    fitted = ", ".join(f"{arm[n]:.3f} mm ({n})" for n in exp.approximate)
    mj_t = t["MuJoCo mj_kinematics + mj_comPos + mj_tendon"]
    batch = t["fivelink kernel, batch"]
    single = t["fivelink kernel, one call per frame"]
    res = agree["residual_nmm"]
    return (
        f"Measured by `make bench-mujoco` (MuJoCo {mujoco.__version__}, fivelink "
        f"{fl.__version__}, {default_threads()} threads, load average "
        f"{os.getloadavg()[0]:.1f}) and `tests/test_mujoco.py`: over the "
        f"54 postures of the OpenSim check MuJoCo's tendon moment arms equal fivelink's to "
        f"{exact:.0e} mm for {', '.join(exp.exact)} and to {fitted} where strands stand in "
        f"for the B and F blocks (the exported paths' own to {agree['to_geometry_mm']:.0e} mm). "
        f"fivelink's optimum for the 10 N load, set as MuJoCo muscle forces, balances the load "
        f"in MuJoCo (`mj_inverse`) to {res['own']:.2f} N·mm in the four task postures, and to "
        f"{res['mujoco_arms']:.0e} N·mm when fivelink optimizes on MuJoCo's moment arms. "
        f"Lengths and moment arms of the nine tendons over 1,001 frames: MuJoCo "
        f"{mj_t * 1e6:.1f} us a frame in a Python loop, fivelink's kernel {batch * 1e6:.1f} us "
        f"batched (MuJoCo / fivelink {mj_t / batch:.1f}x) and {single * 1e6:.1f} us one call "
        f"per frame ({mj_t / single:.2f}x; the call also gives the load's moments and the "
        f"joint reaction maps). Fitting the strands takes {t_fit:.0f} s, once; an export that "
        f"finds them cached {t_export:.1f} s."
    )


def export_times(pm) -> tuple[float, float]:
    """Wall time [s] of fitting the B and F strands without the cache, and of an export that
    finds them cached."""
    from fivelink.export.strands import _fit

    t0 = time.perf_counter()
    for t in pm.tendons:
        for k, b in enumerate(t.blocks):
            if b.kind in "BF":
                _fit(pm.thumb, t, k, 0)
    fit = time.perf_counter() - t0
    export_mjcf(pm)  # fills the cache if it was empty
    t0 = time.perf_counter()
    export_mjcf(pm)
    return fit, time.perf_counter() - t0


def main() -> int:
    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    t_fit, t_export = export_times(pm)
    exp = export_mjcf(pm)
    m = mujoco.MjModel.from_xml_string(exp.xml)
    d = mujoco.MjData(m)
    qs = trajectory(pm.thumb.skeleton)
    t = timings(pm, m, d, qs)
    agree = agreement(pm, exp, m, d)
    print(
        f"MuJoCo {mujoco.__version__} vs fivelink {fl.__version__}: lengths and moment arms of "
        f"9 tendons, {len(qs)} frames, best of {REPEAT}, {default_threads()} threads, same run"
    )
    ref = t["MuJoCo mj_kinematics + mj_comPos + mj_tendon"]
    print(f"{'path':54s} {'us per frame':>13s} {'MuJoCo / this':>14s}")
    for label, s in t.items():
        print(f"{label:54s} {s * 1e6:13.2f} {ref / s:13.2f}x")
    print(
        "largest |MuJoCo - fivelink| moment arm [mm]:",
        {k: f"{v:.2e}" for k, v in agree["arm_mm"].items()},
    )
    print(f"largest |MuJoCo - exported paths| moment arm [mm]: {agree['to_geometry_mm']:.2e}")
    print("largest balance residual [N·mm]:", agree["residual_nmm"])
    print(f"fitting the strands (uncached): {t_fit:.1f} s; a cached export: {t_export:.2f} s")
    text = markdown(exp, t, agree, t_fit, t_export)
    print("\n" + text)
    if "--write" in sys.argv[1:]:
        print(f"wrote {blocks.write('bench-mujoco', text)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
