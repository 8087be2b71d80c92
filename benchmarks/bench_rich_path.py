"""Benchmark: the two speed targets of issue 27, each with its baseline from the same run.

    .venv/bin/python benchmarks/bench_rich_path.py [--cold N] [--calls N]

1. Cold CLI: wall time of ``fivelink solve key-pinch`` in a fresh process with a warm compile
   cache (median of N runs; target <= 0.25 s), next to ``python -c pass`` and
   ``python -c "import numpy"`` (the floor any fivelink command pays).
2. The rich path: ``fivelink.run_posture`` (problem, solution, reactions as objects; median of
   N warm calls; target <= 100 us; at the posture's angles, then at other angles every call),
   next to the kernel's own single call
   (``posture_solver(...)(q, load)``: evaluation, QP and reactions in one C call).

CPU time (user + sys) of the cold runs is printed too: on a shared machine the wall time
includes waiting for a core, and ``uptime``'s load says how busy it was. The cold runs use a
bytecode cache in a temporary ``PYTHONPYCACHEPREFIX`` (as an installed package has its .pyc
files, as ``make bytecode`` writes them for the checkout); the last row has no bytecode at all
(``PYTHONDONTWRITEBYTECODE=1`` and an empty cache prefix: every module compiled, the standard
library's too).
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import median_us  # noqa: E402  (benchmarks/timing.py)


def cold(cmd: list[str], runs: int, env: dict) -> tuple[float, float]:
    """(median wall [s], median CPU user + sys [s]) of ``cmd`` in fresh processes."""
    walls, cpus = [], []
    subprocess.run(cmd, capture_output=True, check=True, env=env)  # warm the caches
    for _ in range(runs):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, capture_output=True, check=True, env=env)
        walls.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cold", type=int, default=10, help="fresh processes per command")
    ap.add_argument("--calls", type=int, default=1000, help="warm calls of the rich path")
    args = ap.parse_args()
    py = sys.executable
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print(f"{f'cold start (median of {args.cold})':44s} {'wall [s]':>9s} {'cpu [s]':>8s}")
    solve = [py, "-m", "fivelink", "solve", "key-pinch"]
    with tempfile.TemporaryDirectory() as prefix:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        env["PYTHONPYCACHEPREFIX"] = prefix
        # no bytecode anywhere: an empty cache prefix that nothing may write to
        no_pyc = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
        no_pyc["PYTHONPYCACHEPREFIX"] = tempfile.mkdtemp(dir=prefix)
        for label, cmd, e in (
            ("python -c pass", [py, "-c", "pass"], env),
            ('python -c "import numpy"', [py, "-c", "import numpy"], env),
            ("fivelink solve key-pinch (target <= 0.25 s)", solve, env),
            ("  the same, no bytecode at all", solve, no_pyc),
        ):
            wall, cpu = cold(cmd, args.cold, e)
            print(f"{label:44s} {wall:9.3f} {cpu:8.3f}")

    import numpy as np

    import fivelink as fl

    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    posture = fl.load_posture("key-pinch")
    single = fl.posture_solver(pm, posture=posture)
    kernel = median_us(lambda: single(posture.q, 10.0), args.calls, warmup=50)
    rich = median_us(lambda: fl.run_posture(pm, posture), args.calls, warmup=50)
    # other angles every call (within 0.02 rad of the posture's: inside the joint ranges)
    others = iter(posture.q + np.random.default_rng(0).normal(0.0, 0.02, (args.calls + 50, 5)))
    moved = median_us(lambda: fl.run_posture(pm, posture, q=next(others)), args.calls, warmup=50)
    print(f"\n{f'warm calls (median of {args.calls})':44s} {'[us]':>9s} {'ratio':>8s}")
    print(f"{'kernel single call (baseline)':44s} {kernel:9.1f} {1.0:8.1f}")
    print(f"{'run_posture (target <= 100 us)':44s} {rich:9.1f} {rich / kernel:8.1f}")
    print(f"{'  the same, other angles every call':44s} {moved:9.1f} {moved / kernel:8.1f}")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
