"""Where the arms live (sfcore.robots): the bundled SR-402DD, example-robot-data's arms by name, mesh URIs."""

import numpy as np
import pytest

import sfcore
from sfcore.exceptions import UnknownRobotError
from sfcore.robots import EXAMPLE_ARMS, example_urdf_path


def test_unknown_robot():
    with pytest.raises(UnknownRobotError, match="ur5"):
        sfcore.Arm.from_example("ur55")


@pytest.mark.parametrize("name", sorted(EXAMPLE_ARMS))
def test_every_example_arm_loads_and_evaluates(name):
    arm = sfcore.Arm.from_example(name)
    q = arm.q_home
    assert arm.n == len(arm.joint_names) >= 2
    assert arm.mass(q).shape == (arm.n, arm.n)
    assert np.all(np.linalg.eigvalsh(arm.mass(q)) > 0)
    assert arm.jacobian(q).shape == (arm.m, arm.n)
    assert arm.position(q).shape == (arm.m,)
    assert arm.gravity_jacobian(q).shape == (arm.n, arm.n)
    assert np.all(np.isfinite(arm.forward_dynamics(q, np.zeros(arm.n), np.zeros(arm.n))))


def test_package_uris_resolve_to_files():
    from sfcore.robots import example_urdf_path, resolve_uri

    text = example_urdf_path("ur5").read_text()
    uri = text[text.index("package://"):].split('"')[0]
    assert resolve_uri(uri, example_urdf_path("ur5")).is_file()
    with pytest.raises(sfcore.SfcoreError, match="cannot resolve"):
        resolve_uri("package://no_such_package/mesh.stl")


def test_any_urdf_of_example_robot_data_loads_by_its_file_name():
    from sfcore.robots import shipped_urdfs

    assert "ur5_gripper" in shipped_urdfs() and "ur5_gripper" not in EXAMPLE_ARMS
    arm = sfcore.Arm.from_example("ur5_gripper")
    assert arm.n == 6 and np.all(arm.q_home >= arm.lower_limits) and np.all(arm.q_home <= arm.upper_limits)
    # TALOS's left arm ends in its gripper's joint: that is locked, the tip is the wrist's tool
    # frame, found from the file (the registry names the same one)
    from sfcore.chain import default_tip
    from sfcore.urdf import build_model

    assert default_tip(build_model(example_urdf_path("talos_left_arm"))) == EXAMPLE_ARMS["talos_left_arm"].tip
    with pytest.raises(sfcore.exceptions.BranchingTreeError):
        sfcore.Arm.from_example("talos_full_v2")  # a humanoid: tip= picks the chain
    with pytest.raises(sfcore.exceptions.UnknownRobotError, match="sfcore robots --all") as info:
        sfcore.Arm.from_example("no_such_robot")
    assert "talos_left_arm" in info.value.available and "did you mean" not in str(info.value)


def test_a_misspelt_robot_gets_a_suggestion_not_a_list():
    """`sfcore hit ur55` listed about 80 names, some twice."""
    with pytest.raises(sfcore.exceptions.UnknownRobotError, match="did you mean 'ur5'") as info:
        sfcore.Arm.from_example("ur55")
    assert len(str(info.value)) < 200
    assert len(info.value.available) == len(set(info.value.available))


def test_a_gripper_jaw_is_not_the_default_tip():
    """SO-101: its chain ends in the moving jaw; the arm ends at the gripper's tool frame, and the
    jaw's joint is locked. A finger robot keeps its fingertip (the SO-100: tests/test_chain.py)."""
    from sfcore.chain import default_tip
    from sfcore.urdf import build_model

    assert default_tip(build_model(example_urdf_path("so101"))) == "gripper_frame_link"
    so101 = sfcore.Arm.from_example("so101")
    assert so101.tip == "gripper_frame_link" and so101.n == 5 and "gripper" not in so101.joint_names
    assert sfcore.Arm.from_example("so101", tip="moving_jaw_so101_v1_link").n == 6  # asked for: kept
    assert sfcore.Arm.from_example("finger_edu").tip == "finger_tip_link"
