"""Timing shared by the benchmark scripts (run from this folder's scripts: ``from timing import median_ms``)."""

import statistics
import time


def median_ms(fn, repeat=15):
    """Median wall time of `fn()` over `repeat` calls after one warm-up call, in milliseconds."""
    fn()  # warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)
