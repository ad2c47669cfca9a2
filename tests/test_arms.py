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


def _serial_arms():
    """Every arm loadable by name: the curated ones and every serial-chain URDF of
    example-robot-data (the rest are refused with a named error: branching trees, floating
    bases, non-physical inertias)."""
    import warnings

    from sfcore.robots import EXAMPLE_ARMS, shipped_urdfs

    names = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name in sorted(set(shipped_urdfs()) | set(EXAMPLE_ARMS)):
            try:
                sfcore.Arm.from_example(name)
            except sfcore.SfcoreError:
                continue
            names.append(name)
    return names


SERIAL_ARMS = _serial_arms()
#: The one arm whose potential field meets a joint limit on the way: the Kinova's curated home has
#: joint 5 at 1.0 rad, its limit at 0.52, and the field drives it there at every gain scale tried
#: (0.01-1 times Table I).
ENDS_AT_A_LIMIT = {"kinova"}


def test_every_serial_arm_of_example_robot_data_is_tried():
    assert len(SERIAL_ARMS) >= 25
    assert {"TwoDofs", "double_pendulum_continuous", "finger_edu", "borinot_flying_arm_2", "so100"} <= set(SERIAL_ARMS)


@pytest.mark.parametrize("name", SERIAL_ARMS)
def test_a_hit_is_planned_on_every_serial_arm_that_loads(name):
    """Issue 23: arms by file name started at a singular neutral posture (a stretched planar arm,
    a finger), or had no ball in reach within their limits, or a tip their last joint does not
    move. Each now plans a potential-field hit that passes the ball, its error direction measured."""
    hit = hit_near_home(name)
    if name in ENDS_AT_A_LIMIT:
        assert hit.plan.status == "joint_limit"
        return
    assert hit.plan.status in ("ok", "not_stopped"), hit.plan.status
    assert hit.plan.hit_time is not None and hit.angles is not None and 0.0 <= hit.angles[0] <= 90.0
    arm = hit.arm
    assert np.all(hit.plan.q >= arm.lower_limits - 1e-9) and np.all(hit.plan.q <= arm.upper_limits + 1e-9)


def test_a_light_wrist_plans_with_implicit_damping_and_playback_retraces_the_plan():
    """The SO-101's wrist roll (~1e-5 kg m^2): eq. (17)'s damping, taken at the step's start
    velocity, flipped it over its limit within 3 ms (status joint_limit). Taken at the step's
    end, the plan hits, and a noise-free playback of its torque retraces it."""
    hit = hit_near_home("so101")
    assert hit.plan.status == "ok"
    replay = sfcore.playback(hit.arm, hit.plan)
    assert np.max(np.abs(replay - hit.plan.p)) < 1e-9


def test_singular_values_of_an_arm_under_gravity_print_in_powers_of_ten():
    """`sfcore hit` printed the UR5's as 122949748713.0286."""
    text = hit_near_home("ur5").format()
    values = text.splitlines()[-1].split(")")[-1]
    assert "e+0" in values and all(len(v.strip()) <= 10 for v in values.split(","))
