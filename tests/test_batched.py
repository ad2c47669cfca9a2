"""The batched methods of an arm (sfcore.batched) against Pinocchio's single-posture algorithms."""

import numpy as np
import pinocchio as pin
import pytest

import sfcore


@pytest.mark.parametrize("name", ["sr402dd", "ur5", "panda", "kinova", "z1"])
def test_batched_kinematics_and_dynamics_match_pinocchio(name, rng):
    arm = sfcore.Arm.from_example(name)
    q = rng.uniform(-np.pi, np.pi, (16, arm.n))
    v = rng.normal(0, 2, (16, arm.n))
    tau = rng.normal(0, 5, (16, arm.n))
    data = arm.model.createData()
    for k in range(16):
        pin.framesForwardKinematics(arm.model, data, arm.pin_q(q[k]))
        np.testing.assert_allclose(arm.world_position_batch(q)[k], data.oMf[arm.tip_id].translation,
                                   atol=1e-12)
    np.testing.assert_allclose(arm.forward_dynamics_batch(q, v, tau),
                               np.stack([arm.forward_dynamics(*x) for x in zip(q, v, tau)]), atol=1e-9)
