"""An arm's limits against a motion (sfcore.limits), planning nothing: closed forms on the
SR-402DD and a bound that no planned motion beats."""

import numpy as np
import pytest

import sfcore
from sfcore.limits import earliest_hit, joint_over_limit, speed_over_limit, torque_over_limit, velocity_limits


def test_the_ratios_are_the_peaks_over_the_urdf_limits():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    line = sfcore.plan_straight_line(arm, [0.22, 0.0], [0.30, 0.20], 0.2)
    np.testing.assert_allclose(velocity_limits(arm), np.asarray(arm.model.velocityLimit)[: arm.n])
    expected = np.max(np.abs(line.tau).max(axis=0) / arm.effort_limits)
    assert torque_over_limit(arm, line) == expected
    assert speed_over_limit(arm, line) == np.max(np.abs(line.v).max(axis=0) / velocity_limits(arm))


def test_the_earliest_hit_is_the_distance_over_the_fastest_tip_speed():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    v = velocity_limits(arm)
    lengths = np.linalg.norm(arm.chain.translations, axis=1)
    tip = np.linalg.norm(arm.chain.tip_offset)
    fastest = v[0] * (lengths[1:].sum() + tip) + v[1] * (lengths[2:].sum() + tip)  # 2 revolute joints
    assert earliest_hit(arm, [0.22, 0.0], [0.30, 0.20]) == np.hypot(0.08, 0.20) / fastest


def test_the_joint_excursion_is_how_far_past_a_position_limit_and_zero_within():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    line = sfcore.plan_straight_line(arm, [0.22, 0.0], [0.30, 0.20], 0.2)
    assert np.all(np.isfinite(arm.lower_limits)) and joint_over_limit(arm, line) == 0.0
    low = line.q.copy()
    low[5, 1] = arm.lower_limits[1] - 0.25  # one sample of one joint below its limit
    high = line.q.copy()
    high[7, 0] = arm.upper_limits[0] + 0.5
    assert joint_over_limit(arm, line.replace(q=low)) == pytest.approx(0.25)
    assert joint_over_limit(arm, line.replace(q=high)) == pytest.approx(0.5)


def test_a_run_reports_a_motion_past_its_joint_limits_never_ok():
    from sfcore.runs.results import _status

    entry = {"status": "ok", "peak_torque_over_limit": 0.5, "peak_speed_over_limit": 0.5, "joint_over_limit": 0.1}
    assert _status(entry) == "over_joint" and _status({**entry, "joint_over_limit": 0.0}) == "ok"
