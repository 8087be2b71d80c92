"""The benchmarks' timers (imported by the scripts beside it: ``from timing import ...``).

Wall time by ``time.perf_counter``; on a shared machine print ``os.getloadavg()`` beside a
figure (the lead re-measures on a quiet one)."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_us(fn: Callable[[], object], calls: int, warmup: int = 1) -> float:
    """Median wall time [us] of ``calls`` single calls of ``fn`` after ``warmup`` calls
    (imports, compile caches, first-call allocations)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def best_of_us(fn: Callable[[], object], repeat: int, rounds: int = 3, warmup: int = 1) -> float:
    """Best of ``rounds`` mean wall times [us] of ``repeat`` calls, after ``warmup`` calls
    (``rounds=1``: the mean of ``repeat`` calls; ``repeat=1``: the best single call)."""
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        out.append((time.perf_counter() - t0) / repeat)
    return min(out) * 1e6
