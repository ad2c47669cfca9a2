"""URDF diagnostics (sfcore.urdf): every problem named at once, the parser's own reason, mimic
joints, impossible inertias that cannot matter, limits, tips."""

import warnings

import numpy as np
import pytest

import sfcore
from sfcore.exceptions import (
    BranchingTreeError,
    FloatingBaseError,
    InvalidInertiaError,
    UnknownFrameError,
    UrdfNotFoundError,
    UrdfParseError,
)
from sfcore.robots import URDF_DIR

LINK = '<link name="{name}"><inertial><mass value="{mass}"/><inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial></link>'


def urdf(tmp_path, body, name="robot", robot_name="r"):
    path = tmp_path / f"{name}.urdf"
    head = f'<robot name="{robot_name}">' if robot_name else "<robot>"
    path.write_text(head + body + "</robot>")
    return path


def chain(mass="1", inertia="0.01", base_inertia="0.01", joint_extra="", limit='<limit lower="-1" upper="1" effort="1" velocity="1"/>',
          axis="0 0 1"):
    return (LINK.format(name="base", mass="1", i=base_inertia)
            + f'<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="{axis}"/>{limit}{joint_extra}</joint>'
            + LINK.format(name="l1", mass=mass, i=inertia)
            + '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>'
              '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            + LINK.format(name="l2", mass="1", i="0.01"))


def test_a_clean_chain_loads(tmp_path):
    arm = sfcore.Arm.from_urdf(urdf(tmp_path, chain()), axes="xy")
    assert arm.n == 2 and arm.joint_names == ["j1", "j2"]


@pytest.mark.parametrize("body, message", [
    (chain(mass="${m}"), "non-numeric value='${m}' (a xacro expression"),
    (chain(limit=""), "revolute without a <limit>"),
    (chain(limit='<limit lower="1" upper="-1" effort="1" velocity="1"/>'), "lower limit 1.0 > upper limit -1.0"),
    (chain(axis="0 0 0"), "not all 0"),
    (chain().replace('<parent link="l1"/>', '<parent link="nowhere"/>'), "parent link 'nowhere', which does not exist"),
    (chain().replace('name="j2"', 'name="j1"'), "joint 'j1' is defined 2 times"),
    (chain() + '<joint name="j3" type="fixed"><parent link="l2"/><child link="l1"/></joint>', "two parents"),
])
def test_structural_problems_are_named(tmp_path, body, message):
    with pytest.raises(sfcore.exceptions.UrdfParseError, match=message.replace("$", r"\$").replace("{", r"\{").replace("(", r"\(")):
        sfcore.Arm.from_urdf(urdf(tmp_path, body))


def test_every_problem_at_once_and_no_robot_name(tmp_path):
    body = chain(limit='<limit lower="2" upper="1" effort="1" velocity="1"/>').replace('name="j2"', 'name="j1"')
    with pytest.raises(sfcore.exceptions.UrdfParseError) as info:
        sfcore.Arm.from_urdf(urdf(tmp_path, body, robot_name=None))
    text = str(info.value)
    assert "no name attribute" in text and "defined 2 times" in text and "lower limit 2.0 > upper" in text


def test_every_bad_inertia_is_named_and_strict_false_loads(tmp_path):
    # positive definite but I1 + I2 < I3 on both moving links: impossible for a real body
    triangle = '<inertia ixx="0.001" iyy="0.001" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
    body = chain().replace('<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link><joint name="j2"',
                           triangle + '</inertial></link><joint name="j2"')
    body = body[:body.rindex("<inertia")] + triangle + "</inertial></link>"
    path = urdf(tmp_path, body)
    with pytest.raises(sfcore.exceptions.InvalidInertiaError) as info:
        sfcore.Arm.from_urdf(path)
    assert "'l1'" in str(info.value) and "'l2'" in str(info.value) and "strict=False" in str(info.value)
    with pytest.warns(sfcore.exceptions.UrdfWarning, match="loaded anyway"):
        sfcore.Arm.from_urdf(path, strict=False, axes="xy")


def test_an_impossible_inertia_that_cannot_move_only_warns(tmp_path):
    with pytest.warns(sfcore.exceptions.UrdfWarning, match="'base' \\(fixed to the base\\)"):
        arm = sfcore.Arm.from_urdf(urdf(tmp_path, chain(base_inertia="-1")), axes="xy")
    assert np.all(np.isfinite(arm.mass(np.zeros(2))))


def test_a_mimic_joint_on_the_chain_is_refused_and_off_it_is_fine(tmp_path):
    on_chain = chain().replace('<child link="l2"/>', '<child link="l2"/><mimic joint="j1"/>')
    with pytest.raises(sfcore.exceptions.UnsupportedJointError, match="mimic"):
        sfcore.Arm.from_urdf(urdf(tmp_path, on_chain))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        panda = sfcore.Arm.from_example("panda")  # its second finger mimics the first, both locked
    assert "panda_finger_joint2" not in panda.joint_names


def test_a_folder_and_the_parsers_own_reason(tmp_path):
    with pytest.raises(sfcore.exceptions.UrdfNotFoundError, match="is a folder"):
        sfcore.Arm.from_urdf(tmp_path)
    weird = chain().replace('type="revolute"', 'type="wobbly"', 1)
    with pytest.raises(sfcore.exceptions.UrdfParseError, match="cannot build a model"):
        sfcore.Arm.from_urdf(urdf(tmp_path, weird))


def test_a_tip_named_like_a_joint_and_a_link_resolves_to_the_link(tmp_path):
    body = chain() + '<joint name="tool" type="fixed"><parent link="l2"/><child link="tool"/><origin xyz="0.1 0 0"/></joint><link name="tool"/>'
    arm = sfcore.Arm.from_urdf(urdf(tmp_path, body), tip="tool", axes="xy")
    np.testing.assert_allclose(arm.position(np.zeros(2)), [0.3, 0.0], atol=1e-12)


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


@pytest.mark.parametrize("origin", ['<origin xyz="nan 0 0"/>', '<origin xyz="0 inf 0"/>', '<origin rpy="0 nan 0"/>'])
def test_a_non_finite_centre_of_mass_names_its_link(tmp_path, origin):
    """Pinocchio loads a NaN centre of mass without a word, and every dynamics result is NaN."""
    body = chain()
    cut = body.rindex("<mass")
    path = urdf(tmp_path, body[:cut] + origin + body[cut:])
    with pytest.raises(InvalidInertiaError, match=r"link 'l2': .*<origin (xyz|rpy)=.*three finite numbers"):
        sfcore.Arm.from_urdf(path, axes="xy")
