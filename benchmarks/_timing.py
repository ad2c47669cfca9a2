"""Shared helpers of the benchmark scripts."""

import time


def timings(repeats, fn):
    """``repeats`` wall-clock timings of ``fn()`` [s], after one untimed warm-up call."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return times


def best_of(repeats, fn):
    """The shortest of ``repeats`` timings of ``fn()`` [s]: the least disturbed run."""
    return min(timings(repeats, fn))
