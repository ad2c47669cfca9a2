"""What one closed-loop Monte Carlo of the physical setting costs in time and memory: the UR5's
which-motion task under computed torque at 5 Hz, saturating at the effort limits, under the
actuator noise (a floor and a signal-dependent share), a straight line through the ball retimed
to ``--duration`` seconds (the best motion's own hit is about 2 s under computed torque), its
trials streamed (``keep="statistics"``), as the best motion's sampled check plays each candidate.
Prints the run's time (best of 3), tracemalloc's peak (of a fourth run) and the process's maximum
resident set before and after. Run it on this checkout and, for the baseline, on an older one (``PYTHONPATH=CHECKOUT``):

    python benchmarks/closed_loop_memory.py [--trials 1000] [--duration 2.3]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc
import warnings

import numpy as np

import sfcore
from sfcore.runs.scenario import Scenario
from sfcore.runs.which_motion import which_motion_config


def max_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=2.3, help="the line's duration [s]")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    controller = {"kind": "computed_torque", "frequency_hz": 5.0}
    task = Scenario(which_motion_config("ur5", "xyz", args.trials, controller)).task()
    start, ball = np.asarray(task.start), np.asarray(task.target)
    line = sfcore.plan_straight_line(task.arm, start, start + 1.5 * (ball - start), args.duration, q_init=task.q0)
    options = {"noise": task.prediction_noise, "period": task.noise_period, "controller": task.controller,
               "keep": "statistics", "target": ball, "progress": False}
    sfcore.monte_carlo(task.arm, line, trials=10, **options)  # compiled, or loaded from numba's cache
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average); {task.controller.describe()}, "
          f"saturate={task.controller.saturate}, {type(task.prediction_noise).__name__}")
    before = max_rss_mib()
    took = np.inf
    for _ in range(3):  # best of 3, untraced (tracemalloc slows every allocation)
        started = time.perf_counter()
        run = sfcore.monte_carlo(task.arm, line, trials=args.trials, **options)
        took = min(took, time.perf_counter() - started)
    tracemalloc.start()
    traced = sfcore.monte_carlo(task.arm, line, trials=args.trials, **options)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert np.array_equal(traced.miss_distance(ball), run.miss_distance(ball))
    print(f"{args.trials} trials of a {line.n_samples}-sample line in {took:.2f} s (best of 3): tracemalloc's peak "
          f"{peak / 2**20:.1f} MiB; maximum resident set {before:.0f} MiB before the run, {max_rss_mib():.0f} after; "
          f"median miss {1e3 * float(np.median(run.miss_distance(ball))):.6f} mm")


if __name__ == "__main__":
    main()
