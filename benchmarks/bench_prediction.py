"""Prediction against sampling: the time of ``propagate_covariance`` (linear, unscented) and of the
closest approach's ``predict_hit`` (4000 draws) against a 1000-trial Monte Carlo of the same
motion, as ratios (the Monte Carlo's time over the prediction's).

Two tables. The first: the SR-402DD's section V plan at the paper's noise and a UR5 line,
played back (the cases of docs/prediction.md). The second, the closest approach where the
planners and the agreement study use it: physical noise (1 % of each effort limit), the
SR-402DD's Table I plan and the UR5's and Panda's aligned hits, played back and under computed
torque at 5 Hz (CT), each with the time of the controller's law alone (which the Monte Carlo
builds too). The third: computed torque's own recursion (`sfcore.covariance.computed_torque_covariance`,
what the best motion's objective runs) against the general closed loop's on the same motion (the
baseline, in the same run), the best-timed lines of the UR5's and the Panda's which-motion tasks,
constant and actuator (signal-dependent) noise, with the largest difference between the two.

Run: ``python benchmarks/bench_prediction.py`` (``make bench`` runs it too).
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
from _timing import best_of

import sfcore
from sfcore.approach import predict_hit
from sfcore.noise import GaussianNoise
from sfcore.prediction import propagate_covariance
from sfcore.runs import Scenario, section_v
from sfcore.runs.which_motion import which_motion_config


def covariance_rows() -> None:
    paper = section_v()
    arm = paper.arm
    ur5 = sfcore.Arm.from_example("ur5")
    p0 = ur5.position(ur5.q_home)
    end = p0 + np.array([0.1, 0.1, -0.05])
    cases = [("SR-402DD plan", arm, paper.plan("planned"), paper.noise_variance, paper.target),
             ("UR5 line", ur5, sfcore.plan_straight_line(ur5, p0, end, 0.4), 1.0, 0.5 * (p0 + end))]
    print(f"{'case':15} {'steps':>5} {'MC 1000 [s]':>12} {'linear [s]':>11} {'ratio':>7} "
          f"{'unscented [s]':>14} {'ratio':>7} {'closest [s]':>12} {'ratio':>7}")
    for name, a, traj, var, ball in cases:
        t_mc = best_of(5, lambda: sfcore.monte_carlo(a, traj, var, 1000, seed=0, progress=False))
        t_lin = best_of(10, lambda: propagate_covariance(a, traj, var, method="linear"))
        t_uns = best_of(5, lambda: propagate_covariance(a, traj, var, method="unscented"))
        t_hit = best_of(5, lambda: predict_hit(a, traj, ball, var))
        print(f"{name:15} {traj.n_samples - 1:5d} {t_mc:12.3f} {t_lin:11.4f} {t_mc / t_lin:7.1f} {t_uns:14.3f} "
              f"{t_mc / t_uns:7.1f} {t_hit:12.4f} {t_mc / t_hit:7.1f}")


def closest_approach_rows() -> None:
    print("\nthe closest approach at physical noise (1 % of each effort limit), 4000 draws")
    print(f"{'case':34} {'steps':>5} {'MC 1000 [s]':>12} {'law [s]':>8} {'closest [s]':>12} {'ratio':>7}")
    for config, motion in (("paper_hitting", "planned"), ("ur5_hitting", "aligned"), ("panda_hitting", "aligned")):
        scenario = Scenario.load(config)
        arm, target, period = scenario.arm, scenario.target, scenario.config.noise.period
        traj = scenario.plan(motion)
        noise = GaussianNoise((0.01 * arm.effort_limits) ** 2)
        controllers = (("feed-forward", None), ("CT 5 Hz", sfcore.ComputedTorque(frequency_hz=5.0)))
        for label, controller in controllers:
            t_mc = best_of(3, lambda: sfcore.monte_carlo(arm, traj, None, 1000, seed=0, progress=False, period=period,
                                                         noise=noise, controller=controller))
            t_law = 0.0 if controller is None else best_of(3, lambda: controller.law(arm, traj))
            t_hit = best_of(5, lambda: predict_hit(arm, traj, target, noise=noise, period=period,
                                                   controller=controller))
            print(f"{config.split('_')[0] + ' ' + motion + ', ' + label:34} {traj.n_samples - 1:5d} {t_mc:12.3f} "
                  f"{t_law:8.4f} {t_hit:12.4f} {t_mc / t_hit:7.1f}")


@dataclasses.dataclass(frozen=True)
class _GeneralComputedTorque(sfcore.ComputedTorque):
    """Computed torque predicted as any closed loop (the baseline)."""

    def cancelled_error_gains(self, n: int, dt: float) -> None:
        return None


def structured_rows() -> None:
    print("\ncomputed torque at 5 Hz predicted in its own structure, against the general closed loop")
    print(f"{'case':28} {'steps':>5} {'general [ms]':>13} {'own [ms]':>9} {'ratio':>6} {'difference':>11}")
    own, general = sfcore.ComputedTorque(frequency_hz=5.0), _GeneralComputedTorque(frequency_hz=5.0)
    for arm_name in ("ur5", "panda"):
        scenario = Scenario(which_motion_config(arm_name, "xyz", 100, {"kind": "computed_torque", "frequency_hz": 5.0}))
        arm, traj = scenario.arm, scenario.plan("best_line")
        for label, noise in (("constant", {"noise_variance": scenario.noise_variance}),
                             ("actuator", {"noise": scenario.noise})):
            times = [best_of(10, lambda c=c: propagate_covariance(arm, traj, controller=c, **noise))
                     for c in (general, own)]
            a, b = (propagate_covariance(arm, traj, controller=c, **noise).state_covariance for c in (general, own))
            difference = float(np.abs(a - b).max() / np.abs(a).max())
            print(f"{arm_name + ' best line, ' + label:28} {traj.n_samples - 1:5d} {1e3 * times[0]:13.2f} "
                  f"{1e3 * times[1]:9.2f} {times[0] / times[1]:6.2f} {difference:11.1e}")


def main() -> None:
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    covariance_rows()
    closest_approach_rows()
    structured_rows()


if __name__ == "__main__":
    main()
