"""The aligned hit (sfcore.planning.aligned): the physical error runs along the path at the ball,
and it beats the straight line that passes the same ball at the same time, on the planar
reference arm and on a redundant 3-D arm under gravity (300 trials, common random numbers)."""

import warnings

import numpy as np
import pytest

import sfcore
from sfcore.planning import plan_aligned, retimed_line
from sfcore.planning.aligned import hit_path
from sfcore.statistics import hitting_summary, paired_difference


def test_the_path_passes_the_ball_along_the_direction_at_the_hit_time():
    direction = np.array([0.6, 0.8])
    t, p, v, a = hit_path(np.zeros(2), np.array([0.1, 0.1]), direction, 1.2, 0.2, 0.05, 1e-3)
    k = int(round(0.2 / 0.5e-3))
    np.testing.assert_allclose(p[k], [0.1, 0.1], atol=1e-12)
    np.testing.assert_allclose(v[k], 1.2 * direction, atol=1e-9)
    np.testing.assert_allclose(v[0], 0, atol=1e-12)
    np.testing.assert_allclose(v[-1], 0, atol=1e-9)
    # the path is smooth: velocities agree with finite differences of positions
    np.testing.assert_allclose(np.gradient(p, t, axis=0)[1:-1], v[1:-1], atol=2e-3)


def compare(arm, plan, line, variance, trials=300):
    summaries = []
    for trajectory in (plan, line):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sfcore.DivergenceWarning)
            rollouts = sfcore.monte_carlo(arm, trajectory, variance, trials, seed=0)
        summaries.append(hitting_summary(arm, rollouts, plan.target, 0.008))
    return summaries, paired_difference(summaries[0].miss, summaries[1].miss, 0.008)


@pytest.mark.parametrize("case", ["sr402dd", "panda"])
def test_aligned_beats_the_time_matched_line(case):
    if case == "sr402dd":
        arm, variance = sfcore.Arm.sr402dd(), 25.0
        plan = plan_aligned(arm, [0.3, 0.2], 0.149, start=[0.22, 0.0], noise_variance=variance)
        stretch, bar = 1.125, 0.10
    else:
        arm, variance = sfcore.Arm.from_example("panda"), 1.0
        target = arm.position(arm.q_home) + np.array([0.10, 0.15, -0.05])
        plan = plan_aligned(arm, target, 0.186, q0=arm.q_home, noise_variance=variance)
        stretch, bar = 1.5, 0.15  # the bar for 3-D arms: 15 points
    assert plan.status == "ok" and plan.params["peak_torque_over_limit"] <= 1.0
    line = retimed_line(arm, plan.p[0], plan.target, plan.hit_time, stretch=stretch, q_init=plan.q[0])
    (aligned, straight), (difference, low, high) = compare(arm, plan, line, variance)
    assert aligned.cloud_angle < 3.0 < 15.0 < straight.cloud_angle  # measured, at the hit
    assert difference >= bar and low > 0.0, (difference, low, high)


def test_a_brake_time_beyond_the_step_bound_is_refused_before_planning():
    """A brake time of 1e308 s overflowed the sample count (OverflowError)."""
    arm = sfcore.Arm.sr402dd()
    with pytest.raises(sfcore.InvalidInputError, match="brake_time = 1e\\+308 s .* at most 1e\\+07"):
        plan_aligned(arm, (0.3, 0.2), 0.2, start=(0.22, 0.0), brake_time=1e308)
