"""Small timing helpers shared by the benchmarks: repeated batches, robust statistics."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def per_call_ns(fn: Callable[[], object], calls: int, batches: int) -> np.ndarray:
    """Time ``batches`` batches of ``calls`` calls of ``fn``; per-call ns of each batch."""
    fn()
    out = np.empty(batches)
    clock = time.perf_counter_ns
    for b in range(batches):
        t0 = clock()
        for _ in range(calls):
            fn()
        out[b] = (clock() - t0) / calls
    return out


def stats(samples_ns: np.ndarray) -> dict[str, float]:
    """Median, p99 and max of per-call times, in microseconds."""
    us = np.asarray(samples_ns, dtype=float) / 1000.0
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "max_us": float(us.max()),
        "n": int(us.size),
    }
