"""Rollouts (sfcore.rollouts): the statistics read off the loci."""

import numpy as np

import sfcore
from sfcore.control import PD


def test_miss_distance_is_the_closest_approach_up_to_a_divergence(sr402dd, plan):
    rollouts = sfcore.monte_carlo(sr402dd, plan, 25.0, 20, seed=0)
    target = plan.target
    expected = np.min(np.linalg.norm(rollouts.p - target, axis=2), axis=1)
    np.testing.assert_allclose(rollouts.miss_distance(target), expected)
    rollouts.p[0, 100:] = np.nan  # a trial that diverged at sample 100 counts up to there
    assert np.isclose(rollouts.miss_distance(target)[0], np.min(np.linalg.norm(rollouts.p[0, :100] - target, axis=1)))
    assert rollouts.hit_rate(target, 0.008).trials == 20
    np.testing.assert_allclose(rollouts.errors_at([0.1])[:, 0], rollouts.p[:, 100] - plan.p[100])


def test_the_record_names_the_controller(sr402dd, plan):
    open_loop = sfcore.monte_carlo(sr402dd, plan, 25.0, 5, seed=0)
    assert open_loop.to_dict()["controller"] == {"kind": "feedforward"} and open_loop.saturated_fraction == 0.0
    closed = sfcore.monte_carlo(sr402dd, plan, 25.0, 5, seed=0, controller=PD(kp=100.0, kd=10.0))
    assert closed.to_dict()["controller"]["kind"] == "pd" and "controller   pd" in closed.format()
