"""Inverse kinematics (sfcore.ik): the end point reached, the branch kept, out of reach refused."""

import numpy as np
import pytest

import sfcore
from sfcore import solve_ik


@pytest.mark.parametrize("name", ["sr402dd", "ur5", "panda"])
def test_forward_of_inverse_is_the_target(name, rng):
    arm = sfcore.Arm.from_example(name, axes="xy" if name == "sr402dd" else "xyz")
    for _ in range(5):
        q_true = arm.q_home + rng.normal(0, 0.3, arm.n)
        target = arm.position(q_true)
        q = solve_ik(arm, target, arm.q_home)
        assert np.linalg.norm(arm.position(q) - target) < 1e-9


def test_the_branch_of_the_guess_is_kept(sr402dd):
    """The SR-402DD reaches (0.22, 0) with theta2 < 0 or theta2 > 0: the guess picks which
    (closed form: theta2 = -+acos((x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2)))."""
    elbow = np.arccos((0.22**2 - 2 * 0.2**2) / (2 * 0.2 * 0.2))
    down = solve_ik(sr402dd, [0.22, 0.0], [1.0, -2.0])
    up = solve_ik(sr402dd, [0.22, 0.0], [-1.0, 2.0])
    np.testing.assert_allclose([down[1], up[1]], [-elbow, elbow], atol=1e-9)


def test_out_of_reach_is_refused(sr402dd):
    with pytest.raises(sfcore.UnreachableError):
        solve_ik(sr402dd, [0.5, 0.0], sr402dd.q_home)  # l1 + l2 = 0.4 m
    with pytest.raises(sfcore.InvalidInputError):
        solve_ik(sr402dd, [0.3, 0.1, 0.0], sr402dd.q_home)  # three numbers for two axes
