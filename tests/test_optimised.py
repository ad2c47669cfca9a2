"""The optimised hit (sfcore.planning.optimised): it passes the ball at the hit time, within its
speed bounds and the URDF torque limits, never scores below the aligned hit it starts from, and on
two 3-D arms where the aligned hit does not beat the time-matched line (the Kinova's flat cloud,
the xArm7's bent one) it beats that line by at least 15 points on other trials than its own
(300 trials, seed 0; the planner samples seed 1)."""

import warnings

import numpy as np
import pytest

import sfcore
from sfcore.planning import plan_optimised
from sfcore.planning.optimised import smooth_hit_rate
from sfcore.runs.arms import reachable_offset
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SuiteTask
from sfcore.statistics import paired_difference


def test_the_smooth_count_is_a_step_at_the_radius():
    assert smooth_hit_rate(np.array([0.008]), 0.008) == pytest.approx(0.5)
    assert smooth_hit_rate(np.array([0.0, 0.002]), 0.008) == pytest.approx(1.0, abs=1e-3)
    assert smooth_hit_rate(np.array([0.016, 1.0]), 0.008) == pytest.approx(0.0, abs=1e-3)
    assert smooth_hit_rate(np.array([0.007, 0.009]), 0.008) == pytest.approx(0.5)  # symmetric


def test_bad_options_are_named(sr402dd):
    with pytest.raises(sfcore.InvalidInputError, match="max_speed_ratio"):
        plan_optimised(sr402dd, [0.3, 0.2], 0.149, radius=0.008, q0=sr402dd.q_home, noise_variance=25.0,
                       max_speed_ratio=0.5)
    with pytest.raises(sfcore.InvalidInputError, match="radius"):
        plan_optimised(sr402dd, [0.3, 0.2], 0.149, radius=-1.0, q0=sr402dd.q_home, noise_variance=25.0)


def test_the_plan_keeps_its_promises(sr402dd):
    q0 = sfcore.solve_ik(sr402dd, np.array([0.22, 0.0]), sr402dd.q_home)
    plan = plan_optimised(sr402dd, [0.3, 0.2], 0.149, radius=0.008, q0=q0, noise_variance=158.0, evaluations=20,
                          trials=100)
    k = int(round(0.149 / plan.dt))
    np.testing.assert_allclose(plan.p[k], [0.3, 0.2], atol=1e-6)
    mean_speed = np.linalg.norm(np.array([0.3, 0.2]) - plan.p[0]) / 0.149
    assert mean_speed * (1 - 1e-9) <= plan.params["speed"] <= 4 * mean_speed * (1 + 1e-9)
    assert plan.status == "ok" and plan.params["peak_torque_over_limit"] <= 1.0
    assert plan.params["sampled_hit_probability"] >= plan.params["aligned_hit_probability"]
    assert plan.source == "optimised" and plan.params["evaluations"] <= 21


#: The suite's tasks of two arms, with the variances the suite calibrated [N^2 m^2].
CASES = {"kinova": 0.0214, "xarm7": 0.175}


@pytest.mark.parametrize("name", sorted(CASES))
def test_optimised_beats_the_time_matched_line_on_a_3d_arm(name):
    task = SuiteTask(name, "xyz", tuple(reachable_offset(sfcore.Arm.from_example(name))), CASES[name], 0.3)
    scenario = Scenario(task.config(300), check=False)
    plan = scenario.plan("optimised")
    line = scenario.baseline("optimised", "time_matched")
    assert plan.status == "ok" and plan.params["peak_torque_over_limit"] <= 1.0
    misses = []
    for motion in (plan, line):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sfcore.DivergenceWarning)
            misses.append(scenario.monte_carlo(motion, trials=300).miss_distance(scenario.target))
    difference, low, high = paired_difference(misses[0], misses[1], scenario.hit_radius)
    optimised, straight = (sfcore.HitRate.from_misses(m, scenario.hit_radius) for m in misses)
    assert difference >= 0.15 and optimised.low > straight.high, (optimised, straight)
