"""The best motion's SLSQP stages traced on one which-motion task: for each stage (every start,
then its hit time held on a sample), where it starts and ends: the hit time, the predicted r95,
the least limit margin, how far the end point is from the ball, and the best feasible candidate
kept so far. What docs/which-motion.md's "kept the line" diagnosis (the UR10 and the xArm7 at a
required speed under computed torque) was read from.

    python benchmarks/slsqp_stages.py ur10 --speed --ct --iterations 12
"""

from __future__ import annotations

import argparse

import numpy as np

import sfcore.planning.best_motion as best_motion
import sfcore.runs.planners as planners
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SUITE_ARMS
from sfcore.runs.which_motion import which_motion_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arm", choices=[name for name, _ in SUITE_ARMS])
    parser.add_argument("--speed", action="store_true", help="at the suite's required speed (which-motion --speed)")
    parser.add_argument("--ct", action="store_true", help="under computed torque at 5 Hz")
    parser.add_argument("--iterations", type=int, default=80, help="SLSQP iterations per start (default 80)")
    args = parser.parse_args()
    controller = {"kind": "computed_torque", "frequency_hz": 5.0} if args.ct else None
    cfg = which_motion_config(args.arm, dict(SUITE_ARMS)[args.arm], 100, controller, speed=args.speed)
    solve = best_motion._solve

    def traced(problem, x0, scale, lower, upper, iterations, margin):  # type: ignore[no-untyped-def]
        first, before = problem.evaluate(x0), problem.evaluations
        x = solve(problem, x0, scale, lower, upper, iterations, margin)
        last = problem.evaluate(x)
        best = "none" if problem.best is None else f"{1e3 * problem.best[1]:.4f} mm"
        for label, point, out in (("start", x0, first), ("  end", x, last)):
            print(f"{label}: t_h {point[0]:.4f} s, r95 {1e3 * out['r95']:.4f} mm, least margin "
                  f"{out['margins'].min():+.4f}, off the ball {1e3 * np.abs(out['at_ball']).max():.2e} mm", flush=True)
        print(f"       {problem.evaluations - before} evaluations; the best feasible on a sample so far: {best}")
        return x

    plan = best_motion.plan_best_motion

    def with_iterations(*a, **k):  # type: ignore[no-untyped-def]
        return plan(*a, **{**k, "iterations": args.iterations})

    best_motion._solve = traced  # type: ignore[assignment]
    planners.plan_best_motion = with_iterations  # type: ignore[assignment]
    motion = Scenario(cfg).plan("best_motion")
    p = motion.params
    print(f"kept the line: {p['kept_the_line']}; predicted r95 {1e3 * p['predicted_r95_m']:.4f} mm "
          f"(the line's {1e3 * p['predicted_r95_line_m']:.4f})")


if __name__ == "__main__":
    main()
