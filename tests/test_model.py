"""The arm model: closed forms (eq. 11-12), cross-checks between algorithms, finite differences."""

import numpy as np
import pinocchio as pin
import pytest

import sfcore
from sfcore import InvalidInputError
from sfcore.exceptions import InvalidAxesError


def paper_mass(q):
    c2 = np.cos(q[1])
    return np.array([[1.151 + 0.0828 * c2, 0.0758 + 0.0414 * c2], [0.0758 + 0.0414 * c2, 0.0758]])


def paper_bias(q, v):
    s2 = np.sin(q[1])
    return np.array([-0.0828 * v[0] * v[1] * s2 - 0.0414 * v[1] ** 2 * s2, 0.0414 * v[0] ** 2 * s2])


def random_state(rng, arm):
    return rng.uniform(-np.pi, np.pi, arm.n), rng.normal(0, 3, arm.n), rng.normal(0, 10, arm.n)


def test_sr402dd_matches_eq_11_and_12(sr402dd, rng):
    for _ in range(200):
        q, v, _ = random_state(rng, sr402dd)
        np.testing.assert_allclose(sr402dd.mass(q), paper_mass(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(sr402dd.bias(q, v), paper_bias(q, v), rtol=0, atol=1e-12)


def test_sr402dd_is_horizontal(sr402dd, rng):
    q = rng.uniform(-np.pi, np.pi, 2)
    np.testing.assert_allclose(sr402dd.gravity(q), 0.0, atol=1e-14)
    np.testing.assert_allclose(sr402dd.gravity_jacobian(q), 0.0, atol=1e-14)


def test_sr402dd_kinematics_closed_form(sr402dd, rng):
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        x = 0.2 * np.cos(q[0]) + 0.2 * np.cos(q[0] + q[1])
        y = 0.2 * np.sin(q[0]) + 0.2 * np.sin(q[0] + q[1])
        np.testing.assert_allclose(sr402dd.position(q), [x, y], atol=1e-14)
    q = np.array([0.988, -1.977])
    np.testing.assert_allclose(sr402dd.position(q), [0.22, 0.0], atol=5e-4)


def test_mass_is_symmetric_and_matches_rnea_columns(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    mass = ur5.mass(q)
    np.testing.assert_array_equal(mass, mass.T)
    zero = np.zeros(ur5.n)
    g = ur5.inverse_dynamics(q, zero, zero)
    for j in range(ur5.n):
        column = ur5.inverse_dynamics(q, zero, np.eye(ur5.n)[j]) - g
        np.testing.assert_allclose(mass[:, j], column, atol=1e-10)


def test_bias_plus_gravity_is_rnea_at_zero_acceleration(ur5, rng):
    q, v, _ = random_state(rng, ur5)
    np.testing.assert_allclose(ur5.bias(q, v) + ur5.gravity(q),
                               ur5.inverse_dynamics(q, v, np.zeros(ur5.n)), atol=1e-10)


def test_forward_and_inverse_dynamics_are_inverse(ur5, rng):
    q, v, tau = random_state(rng, ur5)
    a = ur5.forward_dynamics(q, v, tau)
    np.testing.assert_allclose(ur5.inverse_dynamics(q, v, a), tau, atol=1e-9)
    np.testing.assert_allclose(ur5.mass(q) @ a + ur5.bias(q, v) + ur5.gravity(q), tau, atol=1e-9)


def test_gravity_jacobian_against_central_differences(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    eps = 1e-6
    numeric = np.column_stack([
        (ur5.gravity(q + eps * e) - ur5.gravity(q - eps * e)) / (2 * eps) for e in np.eye(ur5.n)
    ])
    analytic = ur5.gravity_jacobian(q)
    assert np.abs(analytic).max() > 1.0  # the UR5 is a vertical arm: G is not trivially zero
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-6 * np.abs(analytic).max())


@pytest.mark.parametrize("name", ["sr402dd", "ur5", "panda", "kinova"])
def test_jacobian_against_finite_differences(name, rng):
    arm = sfcore.Arm.from_example(name)
    q = arm.q_home + rng.normal(0, 0.3, arm.n)
    eps = 1e-7
    numeric = np.column_stack([
        (arm.position(q + eps * e) - arm.position(q - eps * e)) / (2 * eps) for e in np.eye(arm.n)
    ])
    np.testing.assert_allclose(arm.jacobian(q), numeric, atol=1e-7)


def test_jacobian_dot_v_against_finite_differences(ur5, rng):
    q, v, _ = random_state(rng, ur5)
    eps = 1e-6
    jdot = (ur5.jacobian(q + eps * v) - ur5.jacobian(q - eps * v)) / (2 * eps)
    np.testing.assert_allclose(ur5.jacobian_dot_v(q, v), jdot @ v, atol=1e-6)


@pytest.mark.parametrize("name", ["sr402dd", "ur5", "panda", "kinova"])
def test_velocity_jacobian_against_finite_differences(name, rng):
    """∂ṗ/∂q at fixed v: the second-order pass (sfcore.passing) maps the state's error to the
    end point's rate with it. The Kinova has continuous joints (Pinocchio's q is cos/sin)."""
    arm = sfcore.Arm.from_example(name)
    q, v = arm.q_home + rng.normal(0, 0.3, arm.n), rng.normal(0, 1.0, arm.n)
    eps = 1e-6
    numeric = np.column_stack([(arm.jacobian(q + eps * e) @ v - arm.jacobian(q - eps * e) @ v) / (2 * eps)
                               for e in np.eye(arm.n)])
    analytic = arm.velocity_jacobian(q, v)
    assert analytic.shape == (arm.m, arm.n) and np.abs(analytic).max() > 0.1
    np.testing.assert_allclose(analytic, numeric, atol=1e-8 * max(1.0, np.abs(numeric).max()))
    np.testing.assert_allclose(arm.velocity_jacobian(q, 2 * v), 2 * analytic, rtol=1e-12, atol=1e-14)  # linear in v


def test_continuous_joints_map_to_cos_sin():
    arm = sfcore.Arm.from_example("kinova")
    assert arm.model.nq == 9 and arm.n == 6
    assert len(arm.continuous_joints) == 3
    q = np.linspace(-3, 3, 6)
    q_pin = arm.pin_q(q)
    assert q_pin.shape == (9,)
    np.testing.assert_allclose(arm.from_pin_q(q_pin), q, atol=1e-12)
    # The angle representation and Pinocchio's agree on the end point when an angle wraps.
    np.testing.assert_allclose(arm.position(q), arm.position(q + 2 * np.pi * (np.arange(6) == 0)),
                               atol=1e-12)


def test_panda_fingers_are_locked():
    arm = sfcore.Arm.from_example("panda")
    assert arm.n == 7
    assert all("finger" not in name for name in arm.joint_names)
    assert arm.full_model.nq == 9 and len(arm.locked_joints) == 2


def test_locked_posture_is_the_one_given():
    closed = sfcore.Arm.from_example("panda", tip="panda_leftfinger")
    assert closed.n == 8  # the finger is on the chain to its own frame
    shut = sfcore.Arm.from_example("panda")
    wide = sfcore.Arm.from_example("panda", locked={"panda_finger_joint1": 0.03})
    finger = []
    for arm in (shut, wide):
        data = arm.model.createData()
        pin.framesForwardKinematics(arm.model, data, arm.pin_q(arm.q_home))
        finger.append(np.array(data.oMf[arm.model.getFrameId("panda_leftfinger")].translation))
    assert np.linalg.norm(finger[1] - finger[0]) == pytest.approx(0.03, abs=1e-9)
    np.testing.assert_allclose(wide.position(wide.q_home), shut.position(shut.q_home))  # the tip is upstream
    with pytest.raises(sfcore.InvalidInputError, match="on the chain"):
        sfcore.Arm.from_example("panda", locked={"panda_joint2": 0.0})
    with pytest.raises(sfcore.InvalidInputError, match="does not exist"):
        sfcore.Arm.from_example("panda", locked={"thumb": 0.0})


def test_output_axes(sr402dd):
    arm = sfcore.Arm.from_example("sr402dd", axes="xyz")
    q = np.array([0.3, -1.0])
    assert arm.m == 3
    np.testing.assert_allclose(arm.position(q)[:2], sr402dd.position(q))
    np.testing.assert_allclose(arm.jacobian(q)[2], 0.0, atol=1e-15)
    xz = sfcore.Arm.from_example("ur5", axes="zx")
    full = sfcore.Arm.from_example("ur5")
    np.testing.assert_allclose(xz.position(full.q_home), full.position(full.q_home)[[2, 0]])


SCARA = """<robot name="scara"><link name="base"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3" rpy="0 0 0"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
<link name="l1"><inertial><origin xyz="0.1 0 0"/><mass value="2"/><inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.25 0 0" rpy="0.2 -0.1 0.4"/>
  <axis xyz="0 0 1"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
<link name="l2"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/><origin xyz="0 0.1 -0.05" rpy="0 0.5 0"/>
  <axis xyz="0.6 0 0.8"/></joint>
<link name="l3"><inertial><origin xyz="0.05 0 0"/><mass value="0.5"/><inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="tool" type="fixed"><parent link="l3"/><child link="tip"/><origin xyz="0.1 0.02 0.03"/></joint><link name="tip"/>
</robot>"""


def test_mixed_chain_with_unaligned_axes(tmp_path, rng):
    """Revolute, prismatic with a tilted frame, continuous about an unaligned axis: batched FK,
    Jacobian and dynamics agree with Pinocchio and finite differences."""
    path = tmp_path / "scara.urdf"
    path.write_text(SCARA)
    arm = sfcore.Arm.from_urdf(path)
    assert arm.tip == "tip" and arm.n == 3 and arm.model.nq == 4
    q = rng.normal(0, 0.5, (20, 3))
    np.testing.assert_allclose(arm.world_position_batch(q), np.stack([arm.world_position(x) for x in q]), atol=1e-12)
    eps = 1e-7
    numeric = np.column_stack([(arm.position(q[0] + eps * e) - arm.position(q[0] - eps * e)) / (2 * eps)
                               for e in np.eye(3)])
    np.testing.assert_allclose(arm.jacobian(q[0]), numeric, atol=1e-7)
    v, tau = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    np.testing.assert_allclose(arm.inverse_dynamics(q[0], v, arm.forward_dynamics(q[0], v, tau)), tau, atol=1e-9)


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
