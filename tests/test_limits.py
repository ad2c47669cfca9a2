"""An arm's limits against a motion (sfcore.limits), planning nothing: closed forms on the
SR-402DD and a bound that no planned motion beats."""

import numpy as np

import sfcore
from sfcore.limits import earliest_hit, speed_over_limit, torque_over_limit, velocity_limits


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
