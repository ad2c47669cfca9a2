"""Why the SO-101's wind-up swing leaves its cloud off the path in the suite (issue 23): the linear
prediction the planner aligns against, beside 1000 trials, at the suite's calibrated variance and
at a tenth and a hundredth of it.

    python benchmarks/so101_windup.py
"""

import warnings

import numpy as np

from sfcore.prediction import predicted_hit_probability, propagate_covariance
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import calibrate
from sfcore.simulation import monte_carlo


def axis_to_tangent(cov: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Angle [deg] of each covariance's principal axis to the tangent, shape ``(K,)``."""
    axes = np.linalg.eigh(cov)[1][..., -1]
    return np.degrees(np.arccos(np.clip(np.abs(np.sum(axes * tangent, axis=1)), 0.0, 1.0)))


def main() -> None:
    warnings.simplefilter("ignore")
    task = calibrate("so101", "xyz")
    scenario = Scenario(task.config(1000), check=False)
    arm, target, radius = scenario.arm, scenario.target, scenario.hit_radius
    windup = scenario.plan("windup")
    hit = int(round(windup.hit_time / windup.dt))
    speed = np.linalg.norm(windup.p_dot[1:hit + 1], axis=1, keepdims=True)
    tangent = windup.p_dot[1:hit + 1] / speed
    print(f"SO-101 wind-up swing, hit at {windup.hit_time:.3f} s, calibrated variance {task.variance:g} N^2 m^2")
    print(f"{'variance':>10} {'predicted':>10} {'sampled':>8}  axis to tangent before the hit, mean "
          "(predicted / sampled) [deg]  at the hit  sampled/predicted variance at the hit")
    for scale in (1.0, 0.1, 0.01):
        variance = task.variance * scale
        prediction = propagate_covariance(arm, windup, variance)
        rollouts = monte_carlo(arm, windup, variance, 1000, seed=0, progress=False)
        dev = rollouts.p[:, 1:hit + 1] - windup.p[None, 1:hit + 1]
        sampled = np.einsum("nki,nkj->kij", dev, dev) / dev.shape[0]
        predicted = prediction.covariance[1:hit + 1]
        a_pred, a_samp = axis_to_tangent(predicted, tangent), axis_to_tangent(sampled, tangent)
        ratio = np.trace(sampled[-1]) / np.trace(predicted[-1])
        print(f"{scale:>9g}x {predicted_hit_probability(windup, prediction, target, radius):>10.3f} "
              f"{rollouts.hit_rate(target, radius).rate:>8.3f}  {a_pred.mean():8.1f} / {a_samp.mean():5.1f}"
              f"{a_pred[-1]:29.1f} / {a_samp[-1]:5.1f}  {ratio:10.2f}")


if __name__ == "__main__":
    main()
