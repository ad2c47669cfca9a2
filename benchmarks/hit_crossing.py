"""Where the batting average of the SR-402DD's Table I plan is decided (docs/results.md).

For the plan executed feed-forward and under each controller at 2 Hz, the noise scaled so that
the closed-loop prediction's batting average is 90 % (as in ``sfcore feedback agreement``), this
prints the predicted batting average (the Gaussian at the hit sample), the same formula with the
*sampled* covariance at that sample, the share of trials within the radius *at* that sample, the
closest approach's prediction (`sfcore.approach.predict_hit`) and the Monte Carlo batting average
(the closest approach over the whole motion). Run: ``python benchmarks/hit_crossing.py``.
"""

from __future__ import annotations

import numpy as np

import sfcore
from sfcore.approach import predict_hit
from sfcore.prediction import ErrorPrediction, predicted_hit_probability
from sfcore.runs import Scenario
from sfcore.runs.feedback_study import _scale_for, study_controllers


def main() -> None:
    scenario = Scenario.load("paper_hitting")
    arm, target, radius = scenario.arm, scenario.target, scenario.hit_radius
    plan = scenario.plan("planned")
    k = int(np.argmin(np.linalg.norm(plan.p - target, axis=1)))
    tangent = plan.p_dot[k] / np.linalg.norm(plan.p_dot[k])
    normal = np.array([-tangent[1], tangent[0]])
    print(f"{'controller':22}{'predicted':>10}{'formula, sampled cov':>22}{'within r at t_h':>17}{'closest':>9}"
          f"{'Monte Carlo':>13}")
    for label, controller in study_controllers(scenario, (2.0,)):
        variance, prediction = _scale_for(scenario, plan, controller, "constant")
        runs = sfcore.monte_carlo(arm, plan, variance, 2000, seed=0, controller=controller, progress=False)
        covariance = prediction.covariance.copy()
        covariance[k] = np.cov(runs.p[:, k].T)
        sampled = ErrorPrediction(prediction.t, prediction.mean, covariance, prediction.state_covariance, "sampled")
        within = float(np.mean(np.abs((runs.p[:, k] - target) @ normal) < radius))
        closest = predict_hit(arm, plan, target, variance, period=scenario.config.noise.period, controller=controller)
        print(f"{label:22}{predicted_hit_probability(plan, prediction, target, radius):10.3f}"
              f"{predicted_hit_probability(plan, sampled, target, radius):22.3f}{within:17.3f}"
              f"{closest.hit_probability(radius):9.3f}"
              f"{runs.hit_rate(target, radius).rate:13.3f}")


if __name__ == "__main__":
    main()
