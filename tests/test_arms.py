"""Named arms without a config (sfcore.runs.arms): the plane of a planar arm, a ball in reach,
a hit planned and reported in one call."""

import numpy as np
import pytest

import sfcore
from sfcore.runs.arms import hit_near_home, planar_axes, reachable_offset, robot_catalog


def test_planar_axes_find_the_plane_of_a_planar_arm():
    assert planar_axes("sr402dd") == "xy"  # both joints turn about z
    assert planar_axes("ur5") == "xyz"


def test_the_ball_offset_is_in_reach():
    arm = sfcore.Arm.from_example("ur5")
    offset = reachable_offset(arm)
    target = arm.position(arm.q_home) + offset
    q = sfcore.solve_ik(arm, target, arm.q_home)
    assert np.linalg.norm(arm.position(q) - target) < 1e-9 and 0.05 < np.linalg.norm(offset) < 0.2


def test_a_hit_near_home_reports_itself():
    hit = hit_near_home("sr402dd", offset=[0.08, 0.2])
    d = hit.to_dict()
    assert d["robot"] == "sr402dd" and d["status"] == hit.plan.status and len(d["target_m"]) == 2
    text = hit.format()
    assert "status" in text and "u_N1" in text
    with pytest.raises(sfcore.UnreachableError, match="--offset needs 2 numbers"):
        hit_near_home("sr402dd", offset=[0.1, 0.1, 0.1])


def test_the_catalog_lists_the_curated_arms():
    text = robot_catalog()
    assert all(name in text for name in sfcore.EXAMPLE_ARMS)


def test_a_hit_takes_gain_and_option_overrides():
    weak = hit_near_home("sr402dd", offset=[0.08, 0.2], overrides={"k_h": 20.0, "k_s": 0.0, "time_limit": 1.0})
    assert weak.plan.params["gains"]["before"] == {"k_s": 0.0, "k_h": 20.0, "k_d": 30.0}
    assert weak.plan.params["time_limit"] == 1.0
    with pytest.raises(sfcore.InvalidInputError, match="the options are"):
        hit_near_home("sr402dd", offset=[0.08, 0.2], overrides={"k_q": 1.0})
