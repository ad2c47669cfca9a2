"""Streamed statistics (issue 21): 10^6 trials of the UR5 line with ``keep="statistics"``, its
peak memory (the process's maximum resident set, measured before anything else allocates, and
tracemalloc's peak), and its batting average on the first 10^4 trials against the full-array
path on the same trials.

    python benchmarks/streamed_memory.py [--trials 1000000] [--untraced]

``--untraced`` times the run without tracemalloc, which traces every temporary array and slows
the run several times (its peak is then not measured).
"""

import argparse
import resource
import time
import tracemalloc

import numpy as np

import sfcore
from sfcore.batting import HitRate


def max_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=1_000_000)
    parser.add_argument("--untraced", action="store_true", help="time the run without tracemalloc")
    args = parser.parse_args()
    arm = sfcore.Arm.from_example("ur5")
    p0 = arm.position(arm.q_home)
    target = p0 + np.array([0.05, 0.05, -0.025])
    line = sfcore.plan_straight_line(arm, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399, q_init=arm.q_home)
    variance, radius, first = 150.0, 0.008, 10_000  # a line that hits about a fifth of the time
    sfcore.monte_carlo(arm, line, variance, 10, seed=0, progress=False, keep="statistics", target=target)  # compile
    before = max_rss_mib()
    if not args.untraced:
        tracemalloc.start()
    started = time.perf_counter()
    streamed = sfcore.monte_carlo(arm, line, variance, args.trials, seed=0, progress=False, keep="statistics",
                                  target=target, cloud_times=[0.1, 0.2, 0.3])
    elapsed = time.perf_counter() - started
    _, peak = tracemalloc.get_traced_memory() if not args.untraced else (0, float("nan"))
    tracemalloc.stop()
    rss = max_rss_mib()
    print(f"streamed: {args.trials} trials of the UR5 line ({line.n_samples} samples) in {elapsed:.0f} s: "
          f"{streamed.hit_rate(target, radius)}")
    print(f"  peak memory: the process's maximum resident set {rss:.0f} MiB ({before:.0f} MiB before the run: "
          f"Python, numba, Pinocchio); tracemalloc's peak {peak / 2**20:.0f} MiB")
    full = sfcore.monte_carlo(arm, line, variance, first, seed=0, progress=False)
    print(f"  the full array would hold {full.p.nbytes * args.trials / first / 2**30:.1f} GiB of end points alone")
    head, theirs = HitRate.from_misses(streamed.miss[:first], radius), full.hit_rate(target, radius)
    difference = np.nanmax(np.abs(streamed.miss[:first] - full.miss_distance(target)))
    print(f"  first {first} trials: streamed {head}, full array {theirs}; hits equal: {head.hits == theirs.hits}; "
          f"largest difference of a miss distance {difference:.1e} m")


if __name__ == "__main__":
    main()
