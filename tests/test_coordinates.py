"""sfcore's joint angles against Pinocchio's configurations (sfcore.coordinates): on the Kinova,
whose three continuous joints Pinocchio stores as (cos, sin), the map agrees with Pinocchio's own
neutral configuration and integration, and its inverse returns the angles."""

import numpy as np
import pinocchio as pin

import sfcore
from sfcore.coordinates import CoordinateMap


def test_the_map_is_pinocchios_and_its_inverse_returns_the_angles():
    arm = sfcore.Arm.from_example("kinova")
    coordinates = CoordinateMap(arm.model)
    assert (coordinates.n, coordinates.nq) == (6, 9) and len(coordinates.continuous_v) == 3
    np.testing.assert_allclose(coordinates.to_pin(np.zeros(6)), pin.neutral(arm.model), atol=1e-15)
    q = np.random.default_rng(0).uniform(-3.0, 3.0, (5, 6))
    for row in q:  # integrating the angles from neutral is Pinocchio's own map
        np.testing.assert_allclose(coordinates.to_pin(row), pin.integrate(arm.model, pin.neutral(arm.model), row),
                                   atol=1e-12)
    np.testing.assert_allclose(coordinates.from_pin(coordinates.to_pin(q)), q, atol=1e-12)
    assert arm.pin_q(q[0]).shape == (9,) and arm.continuous_joints == [arm.joint_names[i]
                                                                        for i in coordinates.continuous_v]


def test_an_arm_without_continuous_joints_maps_to_itself():
    arm = sfcore.Arm.from_example("sr402dd", axes="xy")
    q = np.array([0.3, -0.2])
    assert arm.pin_q(q) is not None and np.array_equal(arm.pin_q(q), q) and np.array_equal(arm.from_pin_q(q), q)
