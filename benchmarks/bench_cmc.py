"""``make bench``: the CMC1 model's speed (paper 000: SIMPACK, 300 s for 0.5 s simulated).

One 0.5 s simulation with EPL ramped (the paper's single-muscle protocol), timed after the
model and its start are built (their cost is printed separately), median of 3, this machine.
"""

from __future__ import annotations

import statistics
import time

from fivelink.cmc import build_cmc_model, equilibrium_start, simulate
from fivelink.cmc.sim import ramp

t0 = time.perf_counter()
model = build_cmc_model()
model.trapezium.sampled()
t1 = time.perf_counter()
equilibrium_start(model)
t2 = time.perf_counter()
walls = []
for _ in range(3):
    s = simulate(model, {"EPL": ramp(0.1, 3.3)}, t_end=0.5)
    walls.append(s.wall_s)
print(f"CMC1 model build (meshes, cartilage, contact grid): {t1 - t0:.2f} s")
print(f"equilibrium start (eq. 12, settling, least squares): {t2 - t1:.2f} s")
print(
    f"one 0.5 s simulation (EPL ramp, {s.method}, {s.n_rhs} evaluations): "
    f"{statistics.median(walls):.2f} s wall (median of 3; SIMPACK in the paper: 300 s)"
)
