"""Error-cloud statistics and singular-vector/tangent alignment."""

import numpy as np
import pytest

import sfcore
from sfcore.simulation import Rollouts
from sfcore.statistics import hitting_summary


def test_line_angle_is_sign_free():
    a = np.array([1.0, 0.0])
    assert sfcore.line_angle(a, [0.0, 1.0]) == pytest.approx(90.0)
    assert sfcore.line_angle(a, [-1.0, 0.0]) == pytest.approx(0.0)
    assert sfcore.line_angle(a, [1.0, 1.0]) == pytest.approx(45.0)
    assert np.isnan(sfcore.line_angle(a, [0.0, 0.0]))


def test_error_clouds_recover_a_known_covariance(sr402dd, line):
    """Synthetic rollouts with a known Gaussian error: covariance and axis come back."""
    rng = np.random.default_rng(0)
    axis = np.array([np.cos(0.3), np.sin(0.3)])
    normal = np.array([-axis[1], axis[0]])
    k = line.index_at(0.2)[0]
    errors = rng.standard_normal((20000, 1)) * 0.01 * axis + rng.standard_normal((20000, 1)) * 0.002 * normal
    p = np.repeat(line.p[None], 20000, axis=0)
    p[:, k] += errors
    rollouts = Rollouts(p, None, None, line, np.array([1.0, 1.0]), 1e-3, 0, "euler")
    clouds = sfcore.error_clouds(sr402dd, rollouts, [0.2])
    assert clouds.std_major[0] == pytest.approx(0.01, rel=0.02)
    assert clouds.std_minor[0] == pytest.approx(0.002, rel=0.02)
    assert sfcore.line_angle(clouds.principal_axis[0], axis) < 0.5
    assert clouds.anisotropy[0] == pytest.approx(5.0, rel=0.04)
    u1 = sfcore.output_controllability(sr402dd, line.q[k]).u1
    np.testing.assert_allclose(clouds.angle_to_u1[0], sfcore.line_angle(axis, u1), atol=0.5)
    assert "angle to u_N1" in clouds.format()


def test_tangent_angles_of_the_line(sr402dd, line):
    t, angle = sfcore.tangent_angles(sr402dd, line)
    assert np.isnan(angle[0]) and np.isnan(angle[-1])  # at rest: no tangent
    direction = np.array([0.09, 0.225]) / np.linalg.norm([0.09, 0.225])
    u1 = sfcore.output_controllability_along(sr402dd, line.q[100:101]).u1[0]
    assert angle[100] == pytest.approx(sfcore.line_angle(u1, direction), abs=1e-9)
    mean, worst = sfcore.mean_tangent_angle(sr402dd, line)
    assert 0 <= mean <= worst <= 90


def test_tangent_angles_with_the_gramian_direction(sr402dd, line, ur5):
    _, by_n = sfcore.tangent_angles(sr402dd, line, stride=40)
    _, by_gramian = sfcore.tangent_angles(sr402dd, line, stride=40, direction="gramian")
    np.testing.assert_allclose(by_gramian, by_n, atol=1e-6, equal_nan=True)  # G = 0: the same direction
    with pytest.raises(sfcore.InvalidInputError, match="direction"):
        sfcore.tangent_angles(sr402dd, line, direction="propagated")
    start = ur5.position(ur5.q_home)
    plan = sfcore.plan_potential_field(ur5, start + np.array([0.1, 0.15, -0.05]), q0=ur5.q_home, direction="gramian")
    from sfcore.statistics import planned_direction

    assert planned_direction(plan) == ("gramian", 0.1)
    assert planned_direction(line) == ("N", 0.1)


def test_a_motion_whose_closest_approach_is_its_start_has_no_tangent_angle(sr402dd, line):
    """Found by the validate-then-run property test: a ball at the base, nearest the line's start."""
    rollouts = sfcore.monte_carlo(sr402dd, line, 1.0, 5, seed=0)
    summary = hitting_summary(sr402dd, rollouts, [0.0, 0.0], 0.008)
    assert np.isnan(summary.mean_angle) and np.isnan(summary.max_angle) and summary.hit_time is None


def test_the_summary_gives_the_first_pass_and_says_when_trials_come_back_closer():
    from sfcore.statistics import HittingSummary

    rng = np.random.default_rng(0)
    miss = np.abs(rng.standard_normal(1000)) * 1e-4
    once = HittingSummary(0.3, 0.5, 0.0, 1.0, 2.0, miss, 0.008, first_pass_miss=miss.copy())
    assert once.to_dict()["first_pass_apart_trials"] == 0
    assert once.to_dict()["first_pass_r95_mm"] == once.to_dict()["r95_mm"] and "come back" not in once.format()
    lingering = miss.copy()
    lingering[:300] += 2e-3  # 300 trials whose first pass was 2 mm off, their closest approach later
    back = HittingSummary(0.3, 0.5, 0.0, 1.0, 2.0, miss, 0.008, first_pass_miss=lingering)
    out = back.to_dict()
    assert out["first_pass_apart_trials"] == 300 and out["first_pass_r95_mm"] > 2.0 > out["r95_mm"]
    assert out["first_pass_r95_ci95_mm"][0] <= out["first_pass_r95_mm"] <= out["first_pass_r95_ci95_mm"][1]
    assert "300 trials come back closer than their first pass" in back.format()
    assert "first_pass_r95_mm" not in HittingSummary(0.3, 0.5, 0.0, 1.0, 2.0, miss, 0.008).to_dict()
