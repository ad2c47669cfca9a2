"""The closest-approach prediction (sfcore.approach) against Monte Carlo, where the Gaussian at the
hit sample fails and where it holds; its mean against the simulator without noise; its draws the
same on every call; bad input refused before any work."""

import numpy as np
import pytest

import sfcore
from sfcore.approach import HitPrediction, predict_hit, probability_from_quantiles
from sfcore.exceptions import InvalidInputError
from sfcore.noise import GaussianNoise, SignalDependentNoise
from sfcore.prediction import predicted_hit_probability, propagate_covariance
from sfcore.rollouts import closest_approach
from sfcore.runs import Scenario
from sfcore.runs.feedback_study import _scale_for, study_controllers


@pytest.fixture(scope="module")
def paper():
    scenario = Scenario.load("paper_hitting")
    return scenario, dict(study_controllers(scenario, (2.0, 8.0)))


@pytest.mark.parametrize("label", ["feedforward", "lqr 2 Hz"])
def test_the_bent_cloud_of_the_table_i_plan(paper, label):
    """The Table I plan at the noise that puts the Gaussian at the hit sample at 90 %: the cloud
    bends along the curved path, the trials hit 76-84 %, and the closest approach predicts it
    within 2 points while the Gaussian at the sample is 6-14 points off (docs/prediction.md).
    """
    scenario, controllers = paper
    arm, target, radius, period = scenario.arm, scenario.target, scenario.hit_radius, scenario.config.noise.period
    plan, controller = scenario.plan("planned"), controllers[label]
    variance, prediction = _scale_for(scenario, plan, controller, "constant")
    sampled = sfcore.monte_carlo(arm, plan, variance, 4000, seed=0, period=period, controller=controller,
                                 progress=False).hit_rate(target, radius).rate
    closest = predict_hit(arm, plan, target, variance, period=period, controller=controller).hit_probability(radius)
    at_sample = predicted_hit_probability(plan, prediction, target, radius)
    assert abs(closest - sampled) <= 0.02, (closest, sampled)
    assert abs(at_sample - sampled) > 0.05, (at_sample, sampled)


def test_a_stiff_loop_at_physical_noise_is_decided_by_the_loops_own_departure(paper):
    """Computed torque at 8 Hz on the SR-402DD's line, noise 1 % of the effort limits: the trials
    spread 0.05 mm, while the simulator without noise passes 0.1 mm off the ball (the line's
    analytic velocity is not the Euler step's). At the radius the closest approach gives 90 %,
    the Gaussian at the hit sample, centred on the nominal, says 100 %; the trials hit 90 %.
    """
    scenario, controllers = paper
    arm, target, period = scenario.arm, scenario.target, scenario.config.noise.period
    line, controller = scenario.plan("straight_line"), controllers["computed_torque 8 Hz"]
    noise = GaussianNoise((0.01 * arm.effort_limits) ** 2)
    hit = predict_hit(arm, line, target, noise=noise, period=period, controller=controller)
    radius = float(np.quantile(hit.miss, 0.9))
    sampled = sfcore.monte_carlo(arm, line, None, 4000, seed=0, period=period, controller=controller, noise=noise,
                                 progress=False).hit_rate(target, radius)
    prediction = propagate_covariance(arm, line, period=period, controller=controller, noise=noise)
    assert sampled.low <= hit.hit_probability(radius) <= sampled.high + 0.01, (hit.hit_probability(radius), sampled)
    assert predicted_hit_probability(line, prediction, target, radius) > 0.99


def test_without_noise_every_draw_is_the_simulators_own_run(paper):
    """Zero noise: each draw is the linear loop's mean, which carries the nominal's step residuals;
    it passes the ball where the simulator without noise does, to first order in that departure.
    """
    scenario, controllers = paper
    arm, target = scenario.arm, scenario.target
    line = scenario.plan("straight_line")
    for label in ("feedforward", "pd 8 Hz", "lqr 2 Hz"):
        controller = controllers[label]
        hit = predict_hit(arm, line, target, 0.0, controller=controller, draws=3)
        free = sfcore.monte_carlo(arm, line, 0.0, 1, controller=controller, progress=False)
        simulated = float(closest_approach(free.p, target)[0])
        assert np.all(hit.miss == hit.miss[0])
        assert abs(hit.miss[0] - simulated) < 0.02 * simulated + 1e-7, (label, hit.miss[0], simulated)


def test_in_the_linear_regime_it_is_the_gaussian_across_the_path():
    """A UR5 line played back at a noise whose spread (about 3 mm) is small against the path's
    curvature: the closest approach, the Gaussian across the path at the hit sample and the
    trials agree on the radius of a 50 % hit.
    """
    arm = sfcore.Arm.from_example("ur5")
    p0 = arm.position(arm.q_home)
    ball = p0 + np.array([0.1, 0.1, -0.05])
    line = sfcore.plan_straight_line(arm, p0, p0 + 2 * (ball - p0), 0.4)
    hit = predict_hit(arm, line, ball, 5.0)
    radius = float(np.quantile(hit.miss, 0.5))
    gaussian = predicted_hit_probability(line, propagate_covariance(arm, line, 5.0), ball, radius)
    sampled = sfcore.monte_carlo(arm, line, 5.0, 4000, progress=False).hit_rate(ball, radius)
    assert abs(gaussian - 0.5) < 0.01, gaussian
    assert sampled.low - 0.01 <= hit.hit_probability(radius) <= sampled.high + 0.01, sampled
    assert hit.edge_share <= 0.002


def test_signal_dependent_noise_on_the_line(paper):
    scenario, controllers = paper
    arm, target, period = scenario.arm, scenario.target, scenario.config.noise.period
    line, controller = scenario.plan("straight_line"), controllers["pd 2 Hz"]
    noise = SignalDependentNoise((0.01 * arm.effort_limits) ** 2, 0.05)
    hit = predict_hit(arm, line, target, noise=noise, period=period, controller=controller)
    radius = hit.radius_for(0.9).radius
    sampled = sfcore.monte_carlo(arm, line, None, 4000, seed=0, period=period, controller=controller, noise=noise,
                                 progress=False).hit_rate(target, radius).rate
    assert abs(hit.hit_probability(radius) - sampled) <= 0.02, (hit.hit_probability(radius), sampled)


def test_the_draws_are_the_same_on_every_call_and_block_by_block(paper):
    scenario, _ = paper
    arm, target, plan = scenario.arm, scenario.target, scenario.plan("planned")
    first = predict_hit(arm, plan, target, 100.0, draws=1200, seed=3)
    again = predict_hit(arm, plan, target, 100.0, draws=1200, seed=3)
    shorter = predict_hit(arm, plan, target, 100.0, draws=600, seed=3)
    np.testing.assert_array_equal(first.miss, again.miss)
    np.testing.assert_array_equal(first.miss[:512], shorter.miss[:512])  # the first block is the same stream
    assert not np.array_equal(first.miss, predict_hit(arm, plan, target, 100.0, draws=1200, seed=4).miss)
    assert isinstance(first, HitPrediction) and "draws" in first.format()
    entry = first.to_dict(radius=scenario.hit_radius)
    assert entry["draws"] == 1200 and 0.0 <= entry["batting_average"] <= 1.0 and entry["r95_mm"] > 0
    # a hundred numbers stand for the draws: the batting average at any radius to within a point
    quantiles = entry["miss_quantiles_mm"]
    for radius in (0.5 * quantiles[0], quantiles[10], 0.5 * (quantiles[40] + quantiles[41]), quantiles[-1] * 1.01):
        assert abs(probability_from_quantiles(quantiles, radius) - first.hit_probability(1e-3 * radius)) <= 0.015
    with pytest.raises(InvalidInputError, match="shape"):
        probability_from_quantiles(quantiles[:-1], 1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"draws": 0}, "draws"),
    ({"seed": -1}, "seed"),
    ({"target": [1.0, 2.0, 3.0]}, "target"),
    ({"noise": "loud"}, "NoiseModel"),
    ({"noise_variance": None}, "noise_variance"),
    ({"controller": "pd"}, "Controller"),
    ({"period": -0.01}, "period"),
])
def test_bad_input_is_refused_before_any_work(paper, kwargs, match):
    scenario, _ = paper
    args = {"target": scenario.target, "noise_variance": 1.0, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        predict_hit(scenario.arm, scenario.plan("planned"), **args)


def test_a_path_at_rest_at_the_ball_has_no_closest_approach(paper):
    scenario, _ = paper
    plan = scenario.plan("planned")
    with pytest.raises(InvalidInputError, match="at rest"):
        predict_hit(scenario.arm, plan, plan.p[0], 1.0)
