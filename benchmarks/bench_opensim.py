"""``make bench-opensim``: OpenSim 4.6 StaticOptimization against fivelink on the same 1,001
postures, measured in one invocation on this machine.

OpenSim runs on fivelink's own export (``fivelink export osim``: the five hinge axes as
PinJoints, PathActuators with optimal force = PCSA x 100 N/cm^2 so that SO's sum of squared
activations is fivelink's sum of squared stress, FPL/EPL/EPB as fitted FunctionBasedPaths),
with the same load on the distal phalanx, over a smooth 1,001-frame trajectory through the
joint ranges. The OpenSim side (``osim_so.py``) runs in its own venv and process (the
opensim wheel cannot share one with casadi). This measures time per frame, and prints the
force difference (the fit's and the reserves' effect).

    OSIM_PYTHON=.venv-opensim/bin/python .venv/bin/python benchmarks/bench_opensim.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import fivelink as fl
from fivelink.kernel.engine import default_threads

HERE = Path(__file__).resolve().parent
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


def main() -> None:
    osim_python = os.environ.get("OSIM_PYTHON", str(HERE.parent / ".venv-opensim/bin/python"))
    if not Path(osim_python).exists():
        sys.exit(f"no OpenSim venv at {osim_python}: run `make bench-opensim`")
    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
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
    t0 = time.perf_counter()
    for q in qs[:200]:
        fl.solve_posture(pm, posture, q=q, load_n=LOAD_N)  # an unbalanced frame: ok = False
    t_rich = (time.perf_counter() - t0) / 200
    from fivelink.export import export_osim

    with tempfile.TemporaryDirectory() as tmp:
        exported = Path(tmp) / "export" / "thumb.osim"
        exported.parent.mkdir()
        export_osim(pm).write(exported)  # the same model OpenSim users get
        spec_file = Path(tmp) / "spec.json"
        spec_file.write_text(json.dumps(spec(pm, posture, qs, exported)))
        proc = subprocess.run(
            [osim_python, str(HERE / "osim_so.py"), str(spec_file), str(Path(tmp) / "work")],
            capture_output=True,
            text=True,
        )
    if proc.returncode != 0:
        sys.exit(f"OpenSim run failed:\n{proc.stderr[-2000:]}")
    osim = json.loads(proc.stdout.strip().splitlines()[-1])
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
    diffs = [
        np.nanmax(np.abs(np.array(osim["forces_N"][m])[ok] - batch.forces_N[ok, i]))
        for i, m in enumerate(pm.names)
        if m in osim["forces_N"]
    ]
    print(
        f"fivelink solved {ok.sum()}/{N_FRAMES} frames; largest force difference to OpenSim on "
        f"the exported model {max(diffs):.2f} N (its FPL, EPL, EPB paths are polynomial fits)"
    )


if __name__ == "__main__":
    main()
