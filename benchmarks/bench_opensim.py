"""``make bench-opensim``: OpenSim 4.6 against fivelink on fivelink's own export, measured in
one invocation on this machine: StaticOptimization over the same 1,001 postures (time per
frame and force difference), the cross-check of ``tests/opensim`` (moment arms over 54
postures, SO and joint reactions in the four task postures) and the export's own times.

OpenSim runs on ``fivelink export osim`` as a user gets it (the five hinge axes as PinJoints,
Millard2012EquilibriumMuscles with the capacity set's maximal forces, FPL/EPL/EPB as
function-based paths), with the same load on the distal phalanx, over a smooth 1,001-frame
trajectory through the joint ranges; SO with ideal force generators (the setup ``export
osim-setup`` writes) and, to show what differs otherwise, with the muscles' physiology. The
OpenSim side (``osim_so.py``, ``tests/opensim/osim_check.py``) runs in its own venv and
process (the opensim wheel cannot share one with casadi).

    OSIM_PYTHON=.venv-opensim/bin/python .venv/bin/python benchmarks/bench_opensim.py [--write]

``--write`` replaces the docs' block between '<!-- bench-opensim -->' and
'<!-- /bench-opensim -->' with the paragraph printed last.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import fivelink as fl
from fivelink.kernel.engine import default_threads

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
import blocks  # noqa: E402  (tools/blocks.py: the docs' generated blocks)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
POSTURES = ("key-pinch", "screwdriver", "tip-pinch", "wide-grasp")
N_FRAMES = 1001
LOAD_N = 10.0


def trajectory(skel, n: int = N_FRAMES) -> np.ndarray:
    """A smooth path through the middle 60 % of every joint range [rad] (SO differentiates
    the coordinates: random jumps would be accelerations)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    mid, half = (skel.lower + skel.upper) / 2, (skel.upper - skel.lower) / 2
    freq = np.array([1.0, 1.5, 2.0, 1.25, 1.75])
    return mid + 0.6 * half * np.sin(2 * np.pi * freq * t + np.arange(5))


def spec(pm, posture, qs, model_file: Path) -> dict:
    """What osim_so.py needs: the exported model, names, the load and the trajectory."""
    return {
        "model_file": str(model_file),
        "coordinates": list(fl.JOINT_NAMES),
        "muscles": list(pm.names),
        "load": {
            "body": posture.load.body,
            "point_m": posture.load.point.tolist(),
            "direction": posture.load.direction.tolist(),
            "magnitude_N": LOAD_N,
        },
        "q_rad": qs.tolist(),
        "dt_s": 1e-3,
    }


def run_so(
    osim_python: str, pm, posture, qs, exported: Path, tmp: Path, physiology: bool, dt_s=1e-3
):
    """OpenSim's StaticOptimization over ``qs`` (``dt_s`` [s] apart) on the exported model
    (osim_so.py)."""
    spec_file = tmp / f"spec_{physiology}_{dt_s}.json"
    sp = spec(pm, posture, qs, exported)
    sp["use_muscle_physiology"] = physiology
    sp["dt_s"] = dt_s
    spec_file.write_text(json.dumps(sp))
    proc = subprocess.run(
        [osim_python, str(HERE / "osim_so.py"), str(spec_file), str(tmp / spec_file.stem)],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        sys.exit(f"OpenSim run failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def crosscheck(osim_python: str, pm, exp, tmp: Path) -> dict:
    """The figures of ``tests/opensim``: largest moment-arm difference per muscle over its 54
    postures [mm]; in the four task postures the largest SO force difference to fivelink's
    own optimum [N], the largest joint-reaction difference to fivelink's reactions as OpenSim
    counts them [N, N·mm] and the compression it omits [N]."""
    sys.path.insert(0, str(ROOT))
    from fivelink.export import write_osim_setup
    from fivelink.export.osim_setup import surface_joints
    from tests.opensim.test_crosscheck import _equivalent_reactions, _run_check

    skel = pm.thumb.skeleton
    postures = {n: fl.load_posture(n, skeleton=skel) for n in POSTURES}
    rng = np.random.default_rng(11)
    qs = [p.q for p in postures.values()] + list(rng.uniform(skel.lower, skel.upper, (50, 5)))
    model = tmp / "check" / "thumb.osim"
    model.parent.mkdir()
    exp.write(model)
    setups = {}
    for n, p in postures.items():
        d = tmp / "check" / n
        d.mkdir()
        exp.write(d / "thumb.osim")
        write_osim_setup(pm, p, d, load_n=LOAD_N)
        setups[n] = str(d)
    out, _log = _run_check(osim_python, tmp / "check", model, qs, setups)
    _, ours = fl.paths.moment_arms_batch(pm, np.array(qs))
    theirs = np.array(out["moment_arms_m"])
    arm = {m: float(np.abs(theirs[:, i] - ours[:, i]).max() * 1e3) for i, m in enumerate(pm.names)}
    so = jr_f = jr_m = omitted = 0.0
    joints = surface_joints(pm)
    for n, posture in postures.items():
        native = fl.run_posture(pm, posture, load_n=LOAD_N).solution
        forces = out["so"][n]["forces_N"]
        for m, f in zip(native.problem.muscles, native.forces, strict=True):
            so = max(so, abs(forces[m] - f))
        full, _, _ = _equivalent_reactions(pm, posture, forces, set(), LOAD_N)
        fr, mr, centres = _equivalent_reactions(
            pm, posture, forces, set(exp.function_muscles), LOAD_N
        )
        for k, joint in enumerate(joints.values()):
            r = out["jr"][n][joint]
            force = np.array(r["force_N"])
            moment = np.array(r["moment_Nm"]) + np.cross(np.array(r["point_m"]) - centres[k], force)
            jr_f = max(jr_f, float(np.linalg.norm(force - fr[k])))
            jr_m = max(jr_m, float(np.linalg.norm(moment - mr[k])) * 1e3)
            omitted = max(omitted, float(np.linalg.norm(full[k] - fr[k])))
    return {"arm_mm": arm, "so_n": so, "jr_n": jr_f, "jr_nmm": jr_m, "omitted_n": omitted}


def export_times(pm) -> tuple[float, float, float, float]:
    """[s]: fitting the B/F blocks without the cache; an export that finds them cached; a
    second ``fivelink export osim`` on the command line (wall and CPU, the process
    included)."""
    from fivelink.export import export_osim
    from fivelink.export.osim_fits import _fit_paths

    t0 = time.perf_counter()
    _fit_paths(pm)
    fit = time.perf_counter() - t0
    export_osim(pm)  # fills the cache if it was empty
    t0 = time.perf_counter()
    export_osim(pm)
    cached = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "fivelink", "export", "osim", "-o", f"{tmp}/t.osim", "--force"]
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        cli = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return fit, cached, cli, cpu


def markdown(pm, exp, version, t, check, so_ideal, so_phys, times) -> str:
    arm = check["arm_mm"]
    straight = max(arm[n] for n in exp.path_point_muscles)
    fb = ", ".join(f"{arm[n]:.0e} mm ({n})" for n in exp.function_muscles)
    fit, cached, cli, cpu = times
    return (
        f"Measured by `make bench-opensim` (OpenSim {version.split('-')[0]}, fivelink "
        f"{fl.__version__}, load average {os.getloadavg()[0]:.1f}) and `tests/opensim`, on "
        "the export as written (Millard muscles, function-based FPL, EPL, EPB): over 54 "
        f"postures OpenSim's moment arms equal fivelink's to {straight:.0e} mm for the "
        f"path-point muscles and to {fb}; static optimization (ideal force generators) equals "
        f"fivelink's own optimum to {check['so_n']:.0e} N in the four task postures at "
        f"{LOAD_N:g} N, and to {so_ideal[0]:.2f} N over the 1,001 frames of the trajectory "
        "below (moving frames: OpenSim's SO also balances the bones' small inertia, fivelink's "
        f"frames are static; the same frames 1,000 times slower: {so_ideal[1]:.0e} N); "
        f"joint reactions equal fivelink's, counted as OpenSim counts a function-based path, "
        f"to {check['jr_n']:.0e} N and {check['jr_nmm']:.0e} N·mm; the compression of FPL, EPL "
        f"and EPB they omit reaches {check['omitted_n']:.1f} N. With the muscles' physiology "
        "(`use_muscle_physiology` true: force-length factor and pennation at the rigid "
        f"tendon's fibre length) SO's forces differ from fivelink's by up to {so_phys:.1f} N "
        f"over the same frames. Exporting fits the B and F blocks once ({fit:.1f} s); an "
        f"export that finds them cached takes {cached:.2f} s, a second `fivelink export osim` "
        f"{cli:.1f} s wall ({cpu:.1f} s CPU). StaticOptimization on the 1,001 frames: {t['so'] * 1e6:,.0f} us a "
        f"frame against {t['batch'] * 1e6:.1f} us for fivelink's kernel batch "
        f"({t['so'] / t['batch']:,.0f}x), {t['single'] * 1e6:.1f} us one call per frame "
        f"({t['so'] / t['single']:,.0f}x) and {t['rich'] * 1e6:,.0f} us for the rich path "
        f"({t['so'] / t['rich']:,.0f}x)."
    )


def main() -> None:
    osim_python = os.environ.get("OSIM_PYTHON", str(ROOT / ".venv-opensim/bin/python"))
    if not Path(osim_python).exists():
        sys.exit(f"no OpenSim venv at {osim_python}: run `make bench-opensim`")
    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    times = export_times(pm)
    posture = fl.load_posture("key-pinch")
    qs = trajectory(pm.thumb.skeleton)
    solver = fl.posture_solver(pm, posture=posture)
    solver.batch(qs, LOAD_N)  # warm
    t0 = time.perf_counter()
    batch = solver.batch(qs, LOAD_N)
    t_batch = (time.perf_counter() - t0) / N_FRAMES
    t0 = time.perf_counter()
    for q in qs:
        solver(q, LOAD_N)
    t_single = (time.perf_counter() - t0) / N_FRAMES
    fl.solve_posture(pm, posture, q=qs[0], load_n=LOAD_N)  # warm (its kernel solver made once)
    t0 = time.perf_counter()
    for q in qs[:200]:
        fl.solve_posture(pm, posture, q=q, load_n=LOAD_N)  # an unbalanced frame: ok = False
    t_rich = (time.perf_counter() - t0) / 200
    from fivelink.export import export_osim

    exp = export_osim(pm)  # the model OpenSim users get
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        exported = tmp / "export" / "thumb.osim"
        exported.parent.mkdir()
        exp.write(exported)
        osim = run_so(osim_python, pm, posture, qs, exported, tmp, physiology=False)
        phys = run_so(osim_python, pm, posture, qs, exported, tmp, physiology=True)
        # the same frames 1,000 times slower: the bones' inertia 10^6 times smaller
        slow = run_so(osim_python, pm, posture, qs, exported, tmp, physiology=False, dt_s=1.0)
        check = crosscheck(osim_python, pm, exp, tmp)
    so = osim["per_frame_us"] * 1e-6
    print(
        f"OpenSim {osim['opensim']} StaticOptimization vs fivelink {fl.__version__}, {N_FRAMES} "
        f"postures, {LOAD_N:g} N key-pinch load, {default_threads()} threads, same run"
    )
    print(f"{'path':44s} {'us per frame':>13s} {'OpenSim / this':>15s}")
    for label, t in (
        ("OpenSim AnalyzeTool + StaticOptimization", so),
        ("fivelink kernel, batch", t_batch),
        ("fivelink kernel, one call per frame", t_single),
        ("fivelink rich path (solve_posture, 200 frames)", t_rich),
    ):
        print(f"{label:44s} {t * 1e6:13.1f} {so / t:14.0f}x")
    ok = batch.ok

    def largest(run) -> float:
        return max(
            float(np.nanmax(np.abs(np.array(run["forces_N"][m])[ok] - batch.forces_N[ok, i])))
            for i, m in enumerate(pm.names)
            if m in run["forces_N"]
        )

    d_ideal, d_phys, d_slow = largest(osim), largest(phys), largest(slow)
    print(
        f"fivelink solved {ok.sum()}/{N_FRAMES} frames; largest force difference to OpenSim on "
        f"the exported model {d_ideal:.2e} N (ideal force generators), {d_phys:.2f} N (with "
        "the muscles' physiology)"
    )
    print("cross-check:", check)
    print("export times [s] (fit, cached, second CLI export):", times)
    text = markdown(
        pm,
        exp,
        osim["opensim"],
        {"so": so, "batch": t_batch, "single": t_single, "rich": t_rich},
        check,
        (d_ideal, d_slow),
        d_phys,
        times,
    )
    print("\n" + text)
    if "--write" in sys.argv[1:]:
        print(f"wrote {blocks.write('bench-opensim', text)}")


if __name__ == "__main__":
    main()
