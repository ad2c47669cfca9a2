"""Shared helper of the benchmark scripts."""

import time


def best_of(repeats, fn):
    """The shortest of ``repeats`` wall-clock timings of ``fn()`` [s]: the least disturbed run."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)
