"""Benchmark: microseconds per posture for the fast kernel (one call, batched on 1 and all
threads) and for the general backends end to end, one table from one run; ratios are against
the cvxpy + OSQP path measured in the same run.

    .venv/bin/python benchmarks/bench_solve.py [POSTURE] [--n N] [--write]

``--write`` also puts the table into the docs' block ``<!-- bench-solve -->``
(docs/results/performance.md).

End to end = moment arms + load moments + solve + checks + CMC/MP/IP reactions.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

import fivelink as fl
from fivelink.kernel.engine import default_threads

sys.path.insert(0, str(Path(__file__).resolve().parent))
from timing import best_of_us, median_us  # noqa: E402  (benchmarks/timing.py)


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
    ap.add_argument("--n", type=int, default=100_000, help="postures of the batch")
    ap.add_argument("--write", action="store_true", help="write the docs' bench-solve block")
    args = ap.parse_args()

    pm = fl.compile_paths(fl.build_thumb_model(fl.load_skeleton()), fl.load_tendons())
    posture = fl.load_posture(args.posture)
    skel = pm.thumb.skeleton
    qs = np.random.default_rng(0).uniform(skel.lower, skel.upper, size=(args.n, 5))
    solver = fl.posture_solver(pm, posture=posture)
    threads = default_threads()

    rows = []  # (label, us per posture)
    rows.append(
        ("kernel, one call (median of 1000)", median_us(lambda: solver(posture.q, 10.0), 1000))
    )
    for t in sorted({1, threads}):
        s = fl.posture_solver(pm, posture=posture, threads=t)
        us = best_of_us(lambda s=s: s.batch(qs, 10.0), 1) / args.n
        rows.append((f"kernel, batch of {args.n}, {t} thread{'s' if t > 1 else ''}", us))
    rows.append(
        ("rich path, exact (run_posture)", best_of_us(lambda: fl.run_posture(pm, posture), 200))
    )
    for name, label in (
        ("osqp", "cvxpy + OSQP"),
        ("clarabel", "cvxpy + Clarabel"),
        ("ipopt", "CasADi + IPOPT"),
    ):
        rows.append(
            (
                f"{label} (run_posture)",
                best_of_us(lambda name=name: fl.run_posture(pm, posture, solver=name), 30),
            )
        )
    base = dict(rows)["cvxpy + OSQP (run_posture)"]
    batch = fl.solve_batch(pm, qs, posture=posture)
    arms = best_of_us(lambda: fl.moment_arms_batch(pm, qs[:10000]), 1) / 10000

    print(
        f"fivelink {fl.__version__} benchmark, posture {args.posture}, 10 N; {cpu_name()}, "
        f"{os.cpu_count()} cores ({threads} used), Python {platform.python_version()}, "
        f"kernel {'compiled C' if pm.engine.compiled else 'interpreted (no compiler)'}"
    )
    print(f"{'path':46s} {'us per posture':>15s} {'postures/s':>12s} {'vs cvxpy+OSQP':>14s}")
    for label, us in rows:
        print(f"{label:46s} {us:15.2f} {1e6 / us:12.0f} {base / us:13.0f}x")
    from fivelink.sensitivity import default_spreads, run_sensitivity, summarize

    spreads = default_spreads(pm.tendons)
    t0 = time.perf_counter()
    summarize(run_sensitivity([("intact", pm)], posture, spreads, samples=100_000, progress=False))
    t_sens = time.perf_counter() - t0
    print(
        f"sensitivity, {args.posture}, 100000 samples, every group varied, incl. sampling and "
        f"statistics: {t_sens:.1f} s ({t_sens * 10:.0f} us/sample; OpenSim's peer figure, a Python "
        "loop over StaticOptimization, is 13.7 ms/sample: 23 min for 100000)"
    )
    verdicts = (
        f"batch verdicts over the random postures: {batch.ok.sum()} solved, "
        f"{(~batch.ok).sum()} not balanceable; moment arms alone, batched: {arms:.2f} us/posture"
    )
    print(verdicts)
    if args.write:
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
        import blocks  # tools/blocks.py

        md = [
            f"fivelink {fl.__version__}, posture {args.posture}, 10 N; {cpu_name()}, "
            f"{os.cpu_count()} cores ({threads} used), Python {platform.python_version()}, "
            f"kernel {'compiled C' if pm.engine.compiled else 'interpreted (no compiler)'}.",
            "",
            "| path | us per posture | postures/s | vs cvxpy + OSQP |",
            "|---|---|---|---|",
        ]
        md += [f"| {lab} | {us:.2f} | {1e6 / us:,.0f} | {base / us:.0f}x |" for lab, us in rows]
        md += [
            "",
            f"Sensitivity, {args.posture}, 100,000 samples, every group varied, sampling and "
            f"statistics included: {t_sens:.1f} s. {verdicts}.",
        ]
        print(f"wrote {blocks.write('bench-solve', chr(10).join(md))}")
        one, batch_all = rows[0][1], rows[len({1, threads})][1]
        short = (
            f"One posture {one:.1f} us (kernel call, median of 1000; {base / one:.0f}x cvxpy + OSQP),"
            f" {batch_all:.1f} us a posture in a batch of {args.n:,} on {threads} threads"
            f" ({base / batch_all:.0f}x); 100,000 sensitivity samples {t_sens:.1f} s."
        )
        print(f"wrote {blocks.write('bench-solve-short', short)}")


if __name__ == "__main__":
    main()
