"""Where the best motion's time goes with its start free, and what a smaller budget gives: for
each arm (which-motion's task, the actuator noise, feed-forward) and each ``--iterations``, the
plan from nothing in three timed parts, the best-timed line's search, the plan from the task's
start and the free plan (its starts include that plan); the free plan's predicted r95 and its
sampled check's pick (origin, r95 of the check's trials); with ``--trials N``, then N Monte Carlo
trials of the free plan at the which-motion study's noise and seed (``run_experiment``, its r95
with the interval).

    python benchmarks/start_free_budget.py --arms kinova talos_left_arm --iterations 80 40 --trials 10000
    python benchmarks/start_free_budget.py --speed --arms ur3

Both best-motion plans take ``--iterations`` (the `best_motion` kind's option). Check the load
(`uptime`) first; nothing else should run.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from sfcore.runs import run_experiment
from sfcore.runs.config import from_dict
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import FREE, which_motion_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arms", nargs="+", default=["kinova", "talos_left_arm"])
    parser.add_argument("--iterations", type=int, nargs="+", default=[80, 40])
    parser.add_argument("--speed", action="store_true", help="at the speed the hit needs at the ball")
    parser.add_argument("--trials", type=int, default=0, help="Monte Carlo trials of each free plan (0: none)")
    args = parser.parse_args()
    axes = dict(SUITE_ARMS)
    Scenario(from_dict(which_motion_table("sr402dd", "xy", 100))).plan("best_motion")  # numba's kernels, untimed
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the start, {os.cpu_count()} cores")
    print(f"{'arm':16}{'iter.':>6}{'line':>7}{'task start':>11}{'free':>7}{'total [s]':>10}{'predicted':>11}"
          f"{'check [mm]':>11}  {'check pick':28}{'r95 [mm] (95 % CI)':>24}")
    for arm in args.arms:
        for iterations in args.iterations:
            table = which_motion_table(arm, axes[arm], max(args.trials, 100), speed=args.speed, free_start=True)
            for name in ("best_motion", FREE):
                table["motions"][name]["iterations"] = iterations
            scenario = Scenario(from_dict(table))
            seconds = []
            for name in ("best_line", "best_motion", FREE):
                start = time.perf_counter()
                motion = scenario.plan(name)
                seconds.append(time.perf_counter() - start)
            checked = motion.params["sampled_check"]  # empty: no candidate within the limits
            pick = min(checked, key=lambda c: c["sampled_r95_m"]) if checked else {
                "sampled_r95_m": float("nan"), "origin": "none within the limits"}  # 28 characters shown
            sampled = ""
            if args.trials:
                table["motions"] = {FREE: table["motions"][FREE]}
                with tempfile.TemporaryDirectory() as scratch:
                    result = run_experiment(from_dict(table), Path(scratch) / arm, replace=True).to_dict()
                free = result["motions"][FREE]
                low, high = free["r95_ci95_mm"]
                sampled = f"{free['r95_mm']:.3g} ({low:.3g}-{high:.3g})"
            print(f"{arm:16}{iterations:6d}{seconds[0]:7.1f}{seconds[1]:11.1f}{seconds[2]:7.1f}{sum(seconds):10.1f}"
                  f"{motion.params['predicted_r95_m'] * 1e3:11.3g}{pick['sampled_r95_m'] * 1e3:11.3g}  "
                  f"{pick['origin'][:28]:28}{sampled:>24}", flush=True)
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the end")
    print("iter.: SLSQP's gradients from each start of both plans; line, task start, free: the three parts "
          "of the start-free plan from nothing [s]; predicted: its r95 [mm]; check: the least r95 of its "
          "sampled check's trials and the candidate it picked; r95: --trials Monte Carlo trials of the plan")


if __name__ == "__main__":
    main()
