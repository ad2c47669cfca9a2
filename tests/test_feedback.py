"""The compiled feedback law (sfcore.feedback): zero on the nominal, the gains it was given off it."""

import numpy as np
import pytest

from sfcore.control import LQR, PD, ComputedTorque


@pytest.mark.parametrize("controller", [PD(kp=[100.0, 10.0], kd=[10.0, 1.0]), ComputedTorque(frequency_hz=3.0),
                                        LQR(), ComputedTorque(frequency_hz=3.0, delay=0.002)])
def test_the_law_commands_the_nominal_torque_on_the_nominal(sr402dd, plan, controller):
    law = controller.law(sr402dd, plan)
    k = plan.n_samples // 2
    j = k - law.delay_steps
    q, v = np.repeat(plan.q[j:j + 1], 3, axis=0), np.repeat(plan.v[j:j + 1], 3, axis=0)
    tau, saturated, work = np.empty((3, 2)), np.zeros(3, dtype=np.int64), np.empty((3, 2))
    law.command(sr402dd, plan, k, q, v, np.zeros((3, 2)), tau, saturated, work)
    np.testing.assert_allclose(tau, np.repeat(plan.tau[k:k + 1], 3, axis=0), rtol=0, atol=1e-9)


def test_off_the_nominal_the_law_is_its_linearisation(sr402dd, plan, rng):
    """A small offset δx gets δu = -K δx (first order): PD exactly, computed torque to O(δx²)."""
    k = plan.n_samples // 2
    for controller in (PD(kp=[100.0, 10.0], kd=[10.0, 1.0]), ComputedTorque(frequency_hz=3.0)):
        law = controller.law(sr402dd, plan)
        dx = 1e-6 * rng.normal(size=(1, 4))
        q, v = plan.q[k:k + 1] + dx[:, :2], plan.v[k:k + 1] + dx[:, 2:]
        tau, work = np.empty((1, 2)), np.empty((1, 2))
        law.command(sr402dd, plan, k, q, v, np.zeros((1, 2)), tau, np.zeros(1, dtype=np.int64), work)
        np.testing.assert_allclose(tau[0] - plan.tau[k], -law.gains[k] @ dx[0], rtol=1e-4, atol=1e-12)


def test_before_the_delay_has_passed_there_is_no_feedback(sr402dd, plan):
    law = PD(kp=100.0, kd=10.0, delay=0.003).law(sr402dd, plan)
    q = plan.q[:1] + 0.1  # far off, but not yet measured
    tau = np.empty((1, 2))
    law.command(sr402dd, plan, 2, q, plan.v[:1], np.zeros((1, 2)), tau, np.zeros(1, dtype=np.int64), np.empty((1, 2)))
    np.testing.assert_array_equal(tau[0], plan.tau[2])
