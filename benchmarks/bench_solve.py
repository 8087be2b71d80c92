"""Benchmark: microseconds per solve for each backend and end to end, one posture, model
already built. Ratios are against cvxpy + OSQP measured in the same run.

    .venv/bin/python benchmarks/bench_solve.py [POSTURE] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import fivelink as fl
from fivelink.problem import build_problem
from fivelink.reactions import joint_reactions
from fivelink.solvers import SOLVERS, get_backend, solve


def per_call(fn, repeat: int) -> float:
    fn()  # warm up (imports, compilation, caches)
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        times.append((time.perf_counter() - t0) / repeat)
    return min(times) * 1e6  # best of three [us]


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("posture", nargs="?", default="key-pinch")
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()

    thumb = fl.build_thumb_model(fl.load_skeleton())
    pm = fl.compile_paths(thumb, fl.load_tendons())
    posture = fl.load_posture(args.posture)
    problem = build_problem(pm, posture)
    qp = problem.scaled()

    rows = []
    for name in SOLVERS:
        backend = get_backend(name)
        raw = per_call(lambda backend=backend: backend(qp), args.repeat)
        checked = per_call(lambda name=name: solve(problem, name), args.repeat)
        e2e = per_call(
            lambda name=name: joint_reactions(pm, solve(build_problem(pm, posture), name)),
            args.repeat,
        )
        rows.append((name, raw, checked, e2e))
    arms = per_call(lambda: fl.lengths_and_moment_arms(pm, posture.q), args.repeat * 20)
    qs = np.random.default_rng(0).uniform(
        thumb.skeleton.lower, thumb.skeleton.upper, size=(10000, 5)
    )
    batch = per_call(lambda: fl.moment_arms_batch(pm, qs), 3) / len(qs)

    base = {k: v for k, v in zip(("raw", "checked", "e2e"), rows[0][1:], strict=True)}
    print(
        f"fivelink benchmark, posture {args.posture}; {cpu_name()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )
    print(
        f"{'backend':10s} {'backend [us]':>14s} {'ratio':>6s} {'solve+refine+check [us]':>24s} "
        f"{'ratio':>6s} {'end to end [us]':>16s} {'ratio':>6s}"
    )
    for name, raw, checked, e2e in rows:
        print(
            f"{name:10s} {raw:14.0f} {raw / base['raw']:6.2f} {checked:24.0f} "
            f"{checked / base['checked']:6.2f} {e2e:16.0f} {e2e / base['e2e']:6.2f}"
        )
    print(
        f"moment arms, one posture: {arms:.1f} us; batched over 10000 postures (2 threads): "
        f"{batch:.2f} us per posture"
    )
    print("end to end = moment arms + load moments + solve + refine + check + joint reactions")


if __name__ == "__main__":
    main()
