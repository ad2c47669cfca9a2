"""How a best-motion plan spent its gradients: one arm's which-motion plan (the actuator noise,
the start free or from the task's start, feed-forward or under computed torque at 5 Hz), timed
after an untimed warm-up plan (numba's kernels), with how many of its gradients were the adjoint's
and how many were differenced (`MotionProblem.gradient`: a diverged prediction's, or one whose
check failed), its predicted r95 and its sampled check. Check the load (`uptime`) first.

    python benchmarks/gradient_counts.py kinova ff
    python benchmarks/gradient_counts.py xarm7 ct --task-start
"""

from __future__ import annotations

import argparse
import os
import time

from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import FREE, which_motion_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("arm", choices=[name for name, _ in SUITE_ARMS])
    parser.add_argument("controller", choices=["ff", "ct"])
    parser.add_argument("--task-start", action="store_true", help="from the task's start (default: the start free)")
    args = parser.parse_args()
    law = {"kind": "computed_torque", "frequency_hz": 5.0} if args.controller == "ct" else None
    Scenario(which_motion_config("sr402dd", "xy", 100)).plan("best_motion")  # numba's kernels, untimed
    free = not args.task_start
    scenario = Scenario(which_motion_config(args.arm, dict(SUITE_ARMS)[args.arm], 100, law, free_start=free))
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) before")
    start = time.perf_counter()
    motion = scenario.plan(FREE if free else "best_motion")
    seconds = time.perf_counter() - start
    params = motion.params
    checked = ", ".join(f"{c['origin']} {c['sampled_r95_m'] * 1e3:.4g}" for c in params["sampled_check"])
    print(f"{args.arm} {args.controller} {'start free' if free else 'task start'}: {seconds:.1f} s "
          f"(the line's search included), gradients {params['gradients']}, predicted r95 "
          f"{params['predicted_r95_m'] * 1e3:.4g} mm, status {motion.status}; sampled r95 [mm]: {checked}")
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) after")


if __name__ == "__main__":
    main()
