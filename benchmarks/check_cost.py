"""What the best motion's sampled final check (sfcore.planning.sampled_check) costs: one arm's
which-motion task (default the UR5 under computed torque at 5 Hz), its best motion planned given
its best-timed line, with ``--check-trials`` trials per candidate (0: no check), default workers;
prints the time, the evaluations and the plan's hit time and predicted r95. Run it with 0 and with
1000 in turn, and at an older commit's checkout (``PYTHONPATH=CHECKOUT``; a commit without the
check plans as with 0) for the baseline:

    python benchmarks/check_cost.py --check-trials 0
    python benchmarks/check_cost.py --check-trials 1000
"""

from __future__ import annotations

import argparse
import inspect
import os
import time
import warnings

from sfcore.planning.best_motion import plan_best_motion
from sfcore.runs.scenario import Scenario
from sfcore.runs.which_motion import WINDOW, which_motion_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", default="ur5")
    parser.add_argument("--check-trials", type=int, default=1000)
    parser.add_argument("--feed-forward", action="store_true", help="feed-forward instead of computed torque")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    controller = None if args.feed_forward else {"kind": "computed_torque", "frequency_hz": 5.0}
    scenario = Scenario(which_motion_config(args.arm, "xy" if args.arm == "sr402dd" else "xyz", 1000, controller))
    task, line = scenario.task(), scenario.plan("best_line")
    takes_check = "check_trials" in inspect.signature(plan_best_motion).parameters
    extra = {"check_trials": args.check_trials} if takes_check else {}
    print(f"load before: {os.getloadavg()[0]:.2f} (1-min average)")
    start = time.perf_counter()
    motion = plan_best_motion(task.arm, task.start, task.target, WINDOW, q0=task.q0,
                              noise_variance=task.noise_variance, noise=task.prediction_noise,
                              period=task.noise_period, controller=task.controller, dt=task.dt, line=line, **extra)
    took = time.perf_counter() - start
    print(f"{args.arm}: check_trials {extra.get('check_trials', 'none (no check in this commit)')}: {took:.1f} s, "
          f"{motion.params['evaluations']} evaluations, hit at {motion.hit_time:.3f} s, predicted r95 "
          f"{1e3 * motion.params['predicted_r95_m']:.4f} mm")
    print(f"load after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
