"""Prediction against sampling: time of ``propagate_covariance`` against a 1000-trial Monte Carlo
of the same trajectory, as a ratio, for the SR-402DD's section V plan and a UR5 line.

Run: ``python benchmarks/bench_prediction.py`` (``make bench`` runs it too).
"""

from __future__ import annotations

import numpy as np
from _timing import best_of

import sfcore
from sfcore.prediction import propagate_covariance
from sfcore.runs import section_v


def main() -> None:
    paper = section_v()
    arm = paper.arm
    ur5 = sfcore.Arm.from_example("ur5")
    p0 = ur5.position(ur5.q_home)
    cases = [("SR-402DD plan", arm, paper.plan("planned"), paper.noise_variance),
             ("UR5 line", ur5, sfcore.plan_straight_line(ur5, p0, p0 + np.array([0.1, 0.1, -0.05]), 0.4), 1.0)]
    print(f"{'case':15} {'steps':>5} {'MC 1000 [s]':>12} {'linear [s]':>11} {'ratio':>7} "
          f"{'unscented [s]':>14} {'ratio':>7}")
    for name, a, traj, var in cases:
        t_mc = best_of(5, lambda: sfcore.monte_carlo(a, traj, var, 1000, seed=0, progress=False))
        t_lin = best_of(10, lambda: propagate_covariance(a, traj, var, method="linear"))
        t_uns = best_of(5, lambda: propagate_covariance(a, traj, var, method="unscented"))
        print(f"{name:15} {traj.n_samples - 1:5d} {t_mc:12.3f} {t_lin:11.4f} {t_mc / t_lin:7.1f} {t_uns:14.3f} "
              f"{t_mc / t_uns:7.1f}")


if __name__ == "__main__":
    main()
