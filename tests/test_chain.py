"""The chain to the tip (sfcore.chain): frames that share a name, a tip that its last joint does
not move, the locked joints."""

import numpy as np
import pinocchio as pin
import pytest

import sfcore
from sfcore.chain import find_frame, joints_named_apart, reduce_to_chain, tip_off_axis
from sfcore.robots import example_urdf_path
from sfcore.urdf import build_model


def test_a_joint_named_like_a_link_is_renamed_and_the_link_keeps_its_name():
    """The SO-100's joint and link are both ``gripper``: Pinocchio refused to lock that joint
    ("Several frames match"). Renamed, the jaw locks and the tip is the gripper link's body frame."""
    full = build_model(example_urdf_path("so100"))
    apart = joints_named_apart(full)
    assert "gripper_joint" in list(apart.names) and "gripper" not in list(apart.names)
    assert apart.frames[find_frame(apart, "gripper")].type == pin.FrameType.BODY
    assert list(full.names)[-1] == "gripper"  # the model given is not changed
    arm = sfcore.Arm.from_example("so100")
    assert arm.tip == "gripper" and arm.n == 5 and arm.joint_names[-1] == "wrist_roll"
    assert arm.model.frames[arm.tip_id].type == pin.FrameType.BODY
    # asked for by name, the same tip; and the jaw can be locked at a value of its own
    assert sfcore.Arm.from_example("so100", tip="gripper").n == 5
    opened = sfcore.Arm.from_example("so100", tip="gripper", locked={"gripper": 0.5})
    assert np.allclose(opened.position(opened.q_home), arm.position(arm.q_home))  # the jaw is past the tip
    assert opened.reference_q[-1] == 0.5


def test_a_tip_on_its_joint_axis_moves_to_the_link_centre_of_mass():
    """The continuous double pendulum's chain ends in a link frame on its last joint's axis: that
    joint would not move the end point (a zero column of J everywhere). The tip becomes a frame at
    the last link's centre of mass, and J has full rank."""
    full = build_model(example_urdf_path("double_pendulum_continuous"))
    arm = sfcore.Arm.from_example("double_pendulum_continuous", axes="yz")
    assert arm.tip.endswith("_com")
    lever = full.inertias[full.njoints - 1].lever
    frame = arm.model.frames[arm.tip_id]
    assert np.allclose(frame.placement.translation, lever)
    assert np.linalg.matrix_rank(arm.jacobian(arm.q_home)) == 2
    # a tip that its joint moves stays as it is
    assert tip_off_axis(build_model(example_urdf_path("ur5")), "tool0") == "tool0"


def test_an_explicit_tip_is_never_replaced():
    full = build_model(example_urdf_path("double_pendulum_continuous"))
    tip = full.frames[-1].name
    chain = reduce_to_chain(full, tip)
    assert chain.tip == tip


def test_a_locked_joint_that_is_on_the_chain_is_refused():
    with pytest.raises(sfcore.InvalidInputError, match="on the chain"):
        sfcore.Arm.from_example("ur5", locked={"shoulder_pan_joint": 0.0})
