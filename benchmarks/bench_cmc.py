"""``make bench``: the CMC1 model's speed (paper 000: SIMPACK, 300 s for 0.5 s simulated).

Timed on this machine after the model and its start are built (their cost is printed
separately: computed, and loaded from the disk cache as every later command does). Each
figure has its baseline from the same run:

* one 0.5 s simulation with EPL on the paper's ramp (median of 3): the C right-hand side
  against the NumPy one (``FIVELINK_CMC_NUMPY=1``, one run);
* one contact evaluation: the saddle's one-pass contact against the general
  ``contact_wrench`` on the same exact surface;
* ``cmc muscles`` (the eight single-muscle runs) and ``cmc rom`` (the four group runs and the
  fixed axes) on all cores, against the four group runs one after another;
* the fixed-axis fit (vectorised) against the per-sample loop it replaced, on the ROM paths.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fivelink.cmc import build_cmc_model, experiments, simulate
from fivelink.cmc import sim as cmc_sim
from fivelink.cmc.sim import ramp
from fivelink.tissue.contact import contact_wrench

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of_us  # noqa: E402  (benchmarks/timing.py)


@contextlib.contextmanager
def _env(name: str, value: str):
    """The environment variable ``name`` set to ``value`` inside the block, restored after
    (unset if it was)."""
    saved = os.environ.get(name)
    os.environ[name] = value
    try:
        yield
    finally:
        if saved is None:
            del os.environ[name]
        else:
            os.environ[name] = saved


t0 = time.perf_counter()
model = build_cmc_model()
t1 = time.perf_counter()
cmc_sim._start(model)
t2 = time.perf_counter()
with tempfile.TemporaryDirectory() as d, _env("FIVELINK_CACHE_DIR", d):
    cmc_sim._STARTS.clear()
    cmc_sim.equilibrium_start(model)  # computes and stores
    cmc_sim._STARTS.clear()
    t3 = time.perf_counter()
    cmc_sim.equilibrium_start(model)  # loads
    t4 = time.perf_counter()
epl = {"EPL": ramp(0.1, 3.3)}
walls = []
for _ in range(3):
    s = simulate(model, epl, t_end=0.5)
    walls.append(s.wall_s)
with _env("FIVELINK_CMC_NUMPY", "1"):
    slow = simulate(model, epl, t_end=0.5)
start = cmc_sim.equilibrium_start(model)
active = model._active


def per_call(fn, n: int) -> float:
    """The mean wall time [s] of ``n`` calls of ``fn`` (no warm-up call)."""
    return best_of_us(fn, n, rounds=1, warmup=0) * 1e-6


one = per_call(lambda: model.contact(start.rotation, start.position), 500)
general = per_call(
    lambda: contact_wrench(
        active, start.rotation, start.position, model.trapezium, model.law, start.position
    ),
    500,
)
t5 = time.perf_counter()
rows = experiments.single_muscle_table(model)
t6 = time.perf_counter()
r = experiments.rom(model)
axes = experiments.fixed_axes(model, r["_sims"])
t7 = time.perf_counter()
jobs = [{m: (0.0, 1 / 0.3, 1.0) for m in g} for g in model.data["rom"]["groups"].values()]
with _env("FIVELINK_THREADS", "1"):
    t8 = time.perf_counter()
    experiments.run_all(model, jobs)
    t9 = time.perf_counter()


def loop_errors(path, u, point):  # the fixed-axis errors before vectorising (baseline)
    from scipy.spatial.transform import Rotation

    out = []
    for sim, k in path:
        rel = sim.rotations[k] @ sim.rotations[0].T
        th = float(Rotation.from_matrix(rel).as_rotvec() @ u)
        pred = point + Rotation.from_rotvec(th * u).as_matrix() @ (sim.positions[0] - point)
        out.append(np.linalg.norm(pred - sim.positions[k]) / 1e-3)
    return np.array(out)


sims = r["_sims"]
path = [(x, k) for x in (sims["flexion"], sims["extension"]) for k in range(len(x.t[x.intact]))]
u0 = np.array([0.0, 0.0, 1.0])
vec = per_call(lambda: experiments._axis_errors(path, u0, model.com_ref), 20)
loop = per_call(lambda: loop_errors(path, u0, model.com_ref), 3)
print(f"CMC1 model build (meshes, saddle surfaces, elements): {t1 - t0:.2f} s")
print(f"equilibrium start (eq. 12, settling, least squares): {t2 - t1:.2f} s computed,")
print(f"  {t4 - t3:.3f} s loaded from the disk cache")
med = statistics.median(walls)
print(
    f"one 0.5 s simulation (EPL ramp, {s.method}, {s.n_rhs} evaluations): {med:.2f} s wall "
    f"(median of 3) with the C right-hand side; NumPy's {slow.wall_s:.2f} s "
    f"({slow.wall_s / med:.1f}x); SIMPACK in the paper: 300 s ({300 / med:.0f}x)"
)
print(
    f"one contact evaluation ({len(active.areas)} faces): {one * 1e6:.0f} us in one pass, "
    f"{general * 1e6:.0f} us by the general contact_wrench ({general / one:.1f}x)"
)
print(
    f"cmc muscles (8 runs, {experiments.workers()} cores): {t6 - t5:.2f} s; cmc rom (4 runs "
    f"and the fixed axes): {t7 - t6:.2f} s; the 4 runs one after another: {t9 - t8:.2f} s"
)
print(
    f"fixed-axis errors on the flexion-extension path ({len(path)} samples): {vec * 1e3:.2f} ms "
    f"vectorised, {loop * 1e3:.1f} ms by the per-sample loop ({loop / vec:.0f}x)"
)
seated = sum(x["dislocated_at_s"] is None for x in rows)
agree = sum(x["agrees"] for x in rows)
print(
    f"results: {seated} of 8 muscles seated, {agree} of 8 with the paper's signs; ROM F/E "
    f"{r['fe_range_deg']:.1f} deg, A/A {r['aa_range_deg']:.1f} deg"
)
