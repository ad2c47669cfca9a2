"""Compiled batched forward kinematics (sfcore.kinematics) against Pinocchio's own."""

import numpy as np
import pinocchio as pin
import pytest

import sfcore
from sfcore.kinematics import SINCOS_FAST_RANGE, ChainKinematics, sincos, tip_positions


@pytest.mark.parametrize("scale", [1.0, 4.0, 100.0, 1e5])
def test_sincos_within_one_ulp_of_libm(scale, rng):
    x = rng.uniform(-scale, scale, 200_000)
    s, c = np.empty_like(x), np.empty_like(x)
    sincos(x, s, c)
    for ours, exact in ((s, np.sin(x)), (c, np.cos(x))):
        ulps = np.abs(ours - exact) / np.spacing(np.abs(exact))
        assert ulps.max() <= 1.0


def test_sincos_special_values():
    x = np.array([np.nan, np.inf, -np.inf, 0.0, np.pi / 2, np.pi, 3 * np.pi / 2, 2 * SINCOS_FAST_RANGE, -1e300])
    s, c = np.empty_like(x), np.empty_like(x)
    sincos(x, s, c)
    assert np.all(np.isnan(s[:3])) and np.all(np.isnan(c[:3]))
    np.testing.assert_allclose(s[3:], np.sin(x[3:]), atol=1e-15)
    np.testing.assert_allclose(c[3:], np.cos(x[3:]), atol=1e-15)


@pytest.mark.parametrize("name", ["sr402dd", "ur3", "ur5", "ur10", "panda", "kinova", "xarm7", "z1", "double_pendulum"])
def test_tip_positions_match_pinocchio_on_every_registry_arm(name, rng):
    arm = sfcore.Arm.from_example(name)
    q = rng.uniform(-np.pi, np.pi, (50, arm.n))
    data = arm.model.createData()
    expected = np.empty((50, 3))
    for k in range(50):
        pin.framesForwardKinematics(arm.model, data, arm.pin_q(q[k]))
        expected[k] = data.oMf[arm.tip_id].translation
    np.testing.assert_allclose(arm.chain.world_positions(q), expected, atol=1e-13)
    # the Monte Carlo path: outputs on the arm's axes, written into a strided view
    out = np.zeros((50, 7, arm.m))
    tip_positions(q, *arm.chain.arrays, np.array(arm.axes_index, dtype=np.int64), out[:, 3])
    np.testing.assert_allclose(out[:, 3], expected[:, list(arm.axes_index)], atol=1e-13)
    assert not out[:, [0, 1, 2, 4, 5, 6]].any()


def test_leading_shape_is_kept_and_a_wrong_width_is_refused(ur5, rng):
    q = rng.normal(size=(4, 5, 6))
    assert ur5.world_position_batch(q).shape == (4, 5, 3)
    np.testing.assert_allclose(ur5.world_position_batch(q)[2, 3], ur5.world_position(q[2, 3]), atol=1e-13)
    with pytest.raises(sfcore.InvalidInputError, match=r"\(\.\.\., 6\)"):
        ur5.world_position_batch(rng.normal(size=(4, 5)))


def test_prismatic_chain_slides_along_its_axis():
    urdf = """<robot name="slider"><link name="base"/>
    <joint name="s" type="prismatic"><parent link="base"/><child link="l1"/><origin xyz="0.1 0 0" rpy="0.3 0 0"/>
      <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
    <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
    <joint name="tool" type="fixed"><parent link="l1"/><child link="tip"/><origin xyz="0 0 0.2"/></joint><link name="tip"/></robot>"""
    model = pin.buildModelFromXML(urdf)
    chain = ChainKinematics.from_model(model, model.getFrameId("tip"))
    axis = np.array([0.0, np.cos(0.3), np.sin(0.3)])
    tip0 = np.array([0.1, 0.0, 0.0]) + 0.2 * np.array([0.0, -np.sin(0.3), np.cos(0.3)])
    q = np.array([[0.0], [0.5], [-0.25]])
    np.testing.assert_allclose(chain.world_positions(q), tip0 + q * axis, atol=1e-15)


@pytest.mark.parametrize("name", ["ur5", "panda", "kinova", "xarm7", "z1", "sr402dd", "scara"])
def test_tip_terms_are_pinocchios_position_jacobian_and_velocity_product(name, rng, tmp_path):
    """The follower's one-pass p, J and J̇ v (sfcore.kinematics.tip_terms) against Pinocchio's
    frame placement, frame Jacobian and classical acceleration at zero q̈, on the registry arms
    and a revolute-prismatic-continuous chain with tilted frames."""
    from sfcore.kinematics import tip_terms

    if name == "scara":
        from test_model import SCARA

        (tmp_path / "scara.urdf").write_text(SCARA)
        arm = sfcore.Arm.from_urdf(tmp_path / "scara.urdf", axes="xz")
    else:
        arm = sfcore.Arm.from_example(name)
    axes = np.array(arm.axes_index, dtype=np.int64)
    for _ in range(10):
        q, v = rng.uniform(-2, 2, arm.n), rng.uniform(-3, 3, arm.n)
        p, jac, jdv = np.empty(arm.m), np.zeros((arm.m, arm.n)), np.empty(arm.m)
        tip_terms(q, v, *arm.chain.arrays, axes, p, jac, jdv)
        np.testing.assert_allclose(p, arm.position(q), atol=1e-13)
        np.testing.assert_allclose(jac, arm.jacobian(q), atol=1e-13)
        np.testing.assert_allclose(jdv, arm.jacobian_dot_v(q, v), atol=1e-12 * max(1.0, np.abs(jdv).max()))


@pytest.mark.slow
def test_sincos_stays_exact_after_a_fastmath_kernel_compiled_it(tmp_path):
    """numba compiles a callee for a fastmath caller with the caller's flags and keeps that one
    for every caller; sincos states fastmath off, so the ABA (fastmath) compiling it first, with
    an empty cache, leaves it within 1 ulp."""
    import os
    import subprocess
    import sys

    script = """
import numpy as np
import sfcore
from sfcore.aba_lanes import aba_batch
from sfcore.kinematics import sincos
arm = sfcore.Arm.from_example("ur5")
q = np.zeros((4, arm.n))
aba_batch(arm.dynamics, q, q.copy(), q.copy(), np.empty_like(q))
x = np.random.default_rng(0).uniform(-1e5, 1e5, 100_000)
s, c = np.empty_like(x), np.empty_like(x)
sincos(x, s, c)
print(max((np.abs(s - np.sin(x)) / np.spacing(np.abs(np.sin(x)))).max(),
          (np.abs(c - np.cos(x)) / np.spacing(np.abs(np.cos(x)))).max()))
"""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, check=True)
    assert float(out.stdout.split()[-1]) <= 1.0, out.stdout
