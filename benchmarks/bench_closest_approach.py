"""The closest approach of each trial's path to the ball (`sfcore.rollouts.closest_approach`, one
compiled pass per trial) against its numpy reference (`closest_approach_numpy`, 64 trials at a
time), interleaved in one process, on the end points of ``--trials`` Monte Carlo trials of
streamed_memory.py's UR5 line (400 samples): best and median of ``--repeats``, their ratio, and
whether every miss is the same to the bit; and the compiled first pass through an 8 mm contact
radius (``contact_radius=``, the streamed run's second reduction) beside them::

    python benchmarks/bench_closest_approach.py [--trials 20000] [--repeats 7]

Check the load (``uptime``) first; the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import sfcore
from sfcore.rollouts import closest_approach, closest_approach_numpy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=20000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    arm = sfcore.Arm.from_example("ur5")
    p0 = arm.position(arm.q_home)
    target = p0 + np.array([0.05, 0.05, -0.025])
    line = sfcore.plan_straight_line(arm, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.399, q_init=arm.q_home)
    p = sfcore.monte_carlo(arm, line, 150.0, args.trials, seed=0, progress=False).p
    print(f"load average {os.getloadavg()[0]:.2f} at start; one thread; {args.trials} trials x {p.shape[1]} samples")
    kinds = {"compiled": closest_approach, "numpy": closest_approach_numpy,
             "first pass": lambda p, target: closest_approach(p, target, contact_radius=0.008)}
    closest_approach(p[:2], target)  # compile (or load the cache) before timing
    times: dict = {kind: [] for kind in kinds}
    for _ in range(args.repeats):
        for kind, fn in kinds.items():  # interleaved: a change in the load hits both
            start = time.perf_counter()
            fn(p, target)
            times[kind].append(time.perf_counter() - start)
    same = closest_approach(p, target).tobytes() == closest_approach_numpy(p, target).tobytes()
    for kind, t in times.items():
        print(f"{kind:10} best {min(t):.4f} s, median {statistics.median(t):.4f} s")
    ratio = min(times["numpy"]) / min(times["compiled"])
    print(f"x faster (best): {ratio:.1f}; the same bits: {'yes' if same else 'NO'}; the first pass "
          f"{min(times['first pass']) / min(times['compiled']):.2f} times the compiled closest approach's time")


if __name__ == "__main__":
    main()
