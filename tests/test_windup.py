"""The wind-up hit (sfcore.planning.windup): a swing from rest that passes the ball at the hit time
along the predicted error all the way; on two 3-D arms (300 trials, seed 0) the Monte Carlo
cloud's principal axis stays within 10 deg of the path before the hit, and the swing hits at least
15 points more often than the time-matched line from the task's start, with intervals apart."""

import warnings

import numpy as np
import pytest

import sfcore
from sfcore.planning import plan_windup
from sfcore.runs.arms import reachable_offset
from sfcore.runs.scenario import Scenario
from sfcore.runs.suite import SuiteTask
from sfcore.statistics import hitting_summary


def test_the_swing_starts_at_rest_and_passes_the_ball_on_time(sr402dd):
    q0 = sfcore.solve_ik(sr402dd, np.array([0.22, 0.0]), sr402dd.q_home)
    swing = plan_windup(sr402dd, [0.3, 0.2], 0.149, q0=q0, noise_variance=25.0)
    k = int(round(0.149 / swing.dt))
    np.testing.assert_allclose(swing.p[k], [0.3, 0.2], atol=1e-6)
    np.testing.assert_allclose(swing.p_dot[0], 0.0, atol=1e-9)
    length = np.sum(np.linalg.norm(np.diff(swing.p[: k + 1], axis=0), axis=1))
    assert length == pytest.approx(np.linalg.norm(np.array([0.3, 0.2]) - [0.22, 0.0]), rel=0.02)
    assert swing.status == "ok" and swing.params["predicted_mean_angle_before_hit_deg"] < 2.0


def test_bad_options_are_named(sr402dd):
    with pytest.raises(sfcore.InvalidInputError, match="blend"):
        plan_windup(sr402dd, [0.3, 0.2], 0.149, q0=sr402dd.q_home, blend=2.0)
    with pytest.raises(sfcore.InvalidInputError, match="distance"):
        plan_windup(sr402dd, [0.3, 0.2], 0.149, q0=sr402dd.q_home, distance=-0.1)


#: The suite's tasks of two arms, with the variances the suite calibrated [N^2 m^2].
CASES = {"ur3": 0.0216, "z1": 0.435}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_error_runs_along_the_swing_and_it_beats_the_line(name):
    task = SuiteTask(name, "xyz", tuple(reachable_offset(sfcore.Arm.from_example(name))), CASES[name], 0.3)
    scenario = Scenario(task.config(300), check=False)
    swing = scenario.plan("windup")
    line = scenario.baseline("windup", "time_matched")
    assert swing.status == "ok" and swing.params["peak_torque_over_limit"] <= 1.0
    summaries = []
    for motion in (swing, line):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sfcore.DivergenceWarning)
            rollouts = scenario.monte_carlo(motion, trials=300)
        summaries.append(hitting_summary(scenario.arm, rollouts, scenario.target, scenario.hit_radius))
    windup, straight = summaries
    assert windup.cloud_mean_angle <= 10.0 < straight.cloud_mean_angle  # measured, before the hit
    a, b = windup.batting_average(), straight.batting_average()
    assert a.rate - b.rate >= 0.15 and a.low > b.high, (a, b)


def test_the_planners_share_one_keyword_only_head_and_old_positional_calls_warn(sr402dd):
    """Issue 31: plan_aligned, plan_windup, plan_optimised(_windup) take (arm, target, hit_time, *,
    q0=, ...); a call that gave q0 by position still plans, with a DeprecationWarning."""
    import inspect

    from sfcore.planning import plan_aligned, plan_optimised, plan_optimised_windup

    for planner in (plan_aligned, plan_windup, plan_optimised, plan_optimised_windup):
        parameters = list(inspect.signature(planner).parameters.values())
        assert [p.name for p in parameters[:3]] == ["arm", "target", "hit_time"]
        assert all(p.kind is p.KEYWORD_ONLY for p in parameters[3:]) and "q0" in [p.name for p in parameters]
    with pytest.warns(DeprecationWarning, match=r"sfcore.planning.plan_windup: give q0= by name"):
        old = plan_windup(sr402dd, [0.3, 0.2], 0.149, sr402dd.q_home, noise_variance=25.0)
    new = plan_windup(sr402dd, [0.3, 0.2], 0.149, q0=sr402dd.q_home, noise_variance=25.0)
    np.testing.assert_array_equal(old.q, new.q)
