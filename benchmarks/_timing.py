"""Timing shared by the benchmarks."""

from __future__ import annotations

import time

import numpy as np


def best_of(fn, repeat: int) -> float:
    """The shortest wall time of ``repeat`` calls of ``fn()``, s (the least disturbed by
    other load on the machine)."""
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return float(best)
