"""Every bad input raises its own named SfcoreError subclass with a message that helps."""

import numpy as np
import pytest

import sfcore
from sfcore import (
    BranchingTreeError,
    FloatingBaseError,
    InvalidAxesError,
    InvalidInertiaError,
    InvalidInputError,
    SfcoreError,
    UnknownFrameError,
    UnknownRobotError,
    UrdfNotFoundError,
    UrdfParseError,
)
from sfcore.robots import URDF_DIR

GOOD = (URDF_DIR / "sr402dd.urdf").read_text()


def write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_missing_file(tmp_path):
    with pytest.raises(UrdfNotFoundError, match="does not exist"):
        sfcore.Arm.from_urdf(tmp_path / "nope.urdf")


def test_malformed_xml(tmp_path):
    with pytest.raises(UrdfParseError, match="not well-formed"):
        sfcore.Arm.from_urdf(write(tmp_path, GOOD.replace("</robot>", "")))


def test_not_a_urdf(tmp_path):
    with pytest.raises(UrdfParseError, match="<robot>"):
        sfcore.Arm.from_urdf(write(tmp_path, "<sdf/>"))


def test_negative_mass(tmp_path):
    with pytest.raises(InvalidInertiaError, match="link2.*mass"):
        sfcore.Arm.from_urdf(write(tmp_path, GOOD.replace('<mass value="2.07"/>', '<mass value="-2.07"/>')))


def test_massless_moving_chain(tmp_path):
    text = GOOD.replace('<mass value="2.07"/>', '<mass value="0"/>').replace(
        'ixx="0.0551" ixy="0" ixz="0" iyy="0.0551" iyz="0" izz="0.0551"',
        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"')
    with pytest.raises(InvalidInertiaError, match="not positive definite"):
        sfcore.Arm.from_urdf(write(tmp_path, text))


def test_inertia_not_positive_definite(tmp_path):
    text = GOOD.replace('ixx="0.0551" ixy="0" ixz="0" iyy="0.0551" iyz="0" izz="0.0551"',
                        'ixx="0.0551" ixy="0" ixz="0" iyy="-0.0551" iyz="0" izz="0.0551"')
    with pytest.raises(InvalidInertiaError, match="link2.*principal moments"):
        sfcore.Arm.from_urdf(write(tmp_path, text))


def test_inertia_breaking_triangle_inequality(tmp_path):
    text = GOOD.replace('ixx="0.0551" ixy="0" ixz="0" iyy="0.0551" iyz="0" izz="0.0551"',
                        'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.0551"')
    with pytest.raises(InvalidInertiaError, match="triangle"):
        sfcore.Arm.from_urdf(write(tmp_path, text))


def test_unknown_tip_lists_frames():
    with pytest.raises(UnknownFrameError, match="'hand'.*'bat'") as info:
        sfcore.Arm.from_example("sr402dd", tip="hand")
    assert "link2" in info.value.available
    assert info.value.available == sfcore.Arm.sr402dd().frame_names


def test_branching_tree_without_tip_lists_leaves():
    from sfcore.robots import example_urdf_path

    with pytest.raises(BranchingTreeError, match="panda_leftfinger"):
        sfcore.Arm.from_urdf(example_urdf_path("panda"))


def test_floating_base(tmp_path):
    text = GOOD.replace('<joint name="joint1" type="revolute">', '<joint name="joint1" type="floating">')
    with pytest.raises(FloatingBaseError, match="floating"):
        sfcore.Arm.from_urdf(write(tmp_path, text))


def test_unknown_robot():
    with pytest.raises(UnknownRobotError, match="ur5"):
        sfcore.Arm.from_example("ur55")


@pytest.mark.parametrize("axes", ["xw", "", "xx", "xyzx", 3])
def test_bad_axes(axes):
    with pytest.raises(InvalidAxesError):
        sfcore.Arm.from_example("sr402dd", axes=axes)


@pytest.mark.parametrize("method", ["mass", "gravity", "jacobian", "position", "gravity_jacobian"])
def test_bad_posture(sr402dd, method):
    with pytest.raises(InvalidInputError, match=r"shape \(2,\), its shape is \(3,\)"):
        getattr(sr402dd, method)([0.0, 0.0, 0.0])
    with pytest.raises(InvalidInputError, match="NaN"):
        getattr(sr402dd, method)([np.nan, 0.0])


def test_bad_velocity_and_torque(sr402dd):
    q = np.zeros(2)
    with pytest.raises(InvalidInputError, match="v should"):
        sr402dd.bias(q, [1.0])
    with pytest.raises(InvalidInputError, match="tau has NaN"):
        sr402dd.forward_dynamics(q, q, [np.inf, 0.0])
    with pytest.raises(InvalidInputError, match="a should"):
        sr402dd.inverse_dynamics(q, q, np.zeros((2, 2)))
    with pytest.raises(InvalidInputError, match=r"\(K, 2\)"):
        sr402dd.forward_dynamics_batch(np.zeros(2), np.zeros(2), np.zeros(2))


def test_every_error_is_an_sfcore_error():
    for name in sfcore.__all__:
        obj = getattr(sfcore, name)
        if isinstance(obj, type) and issubclass(obj, Exception) and not issubclass(obj, Warning):
            assert issubclass(obj, SfcoreError), name


def test_warnings_are_sfcore_warnings():
    assert issubclass(sfcore.SingularPostureWarning, sfcore.SfcoreWarning)
    assert issubclass(sfcore.SfcoreWarning, UserWarning)
