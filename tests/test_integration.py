"""The shared discretisation (sfcore.integration): steps, their Jacobian, the noise hold."""

import numpy as np
import pytest

import sfcore
from sfcore.integration import (
    euler_step,
    euler_step_inplace,
    euler_step_jacobian,
    hold_factor,
    rk4_step,
)


def test_hold_factor():
    assert hold_factor(1e-3, 1e-3) == 1
    assert hold_factor(1e-3, 5e-3) == 5
    for bad in (1.5e-3, 0.0, np.nan, -1e-3, np.inf):
        with pytest.raises(sfcore.InvalidInputError):
            hold_factor(1e-3, bad)


def test_compiled_euler_is_the_same_arithmetic_bit_for_bit(rng):
    q, v, a = rng.normal(size=(3, 64, 6))
    expected_q, expected_v = euler_step(q, v, a, 1e-3)
    q2, v2 = q.copy(), v.copy()
    euler_step_inplace(q2, v2, a, 1e-3)
    np.testing.assert_array_equal(q2, expected_q)
    np.testing.assert_array_equal(v2, expected_v)


def test_rk4_on_the_harmonic_oscillator():
    """q̈ = -ω² q from (1, 0): RK4's error after one period is O(dt^4) of the closed form."""
    omega, dt = 2.0 * np.pi, 1e-3
    q, v = np.array([1.0]), np.array([0.0])
    for _ in range(1000):
        q, v = rk4_step(q, v, dt, lambda _, qq, vv: -omega**2 * qq)
    assert abs(q[0] - 1.0) < 1e-9 and abs(v[0]) < 1e-8


def test_step_jacobian_matches_finite_differences_of_the_step(ur5, rng):
    q, v, tau = ur5.q_home + rng.normal(0, 0.2, 6), rng.normal(0, 1, 6), rng.normal(0, 5, 6)
    dt, eps = 1e-3, 1e-6
    step = euler_step_jacobian(ur5, q, v, tau, dt)

    def advance(x):
        qq, vv, w = x[:6], x[6:12], x[12:]
        q1, v1 = euler_step(qq, vv, ur5.forward_dynamics(qq, vv, tau + w), dt)
        return np.concatenate([q1, v1, w])

    x0 = np.concatenate([q, v, np.zeros(6)])
    numeric = np.column_stack([(advance(x0 + eps * e) - advance(x0 - eps * e)) / (2 * eps) for e in np.eye(18)])
    np.testing.assert_allclose(step, numeric, atol=1e-7)


def test_planner_and_simulator_share_the_step(sr402dd, plan):
    """A noise-free playback of a plan retraces it exactly: the same Euler arithmetic."""
    np.testing.assert_allclose(sfcore.playback(sr402dd, plan), plan.p, atol=1e-12)


def test_euler_rates_are_retraced_exactly_by_the_step(rng):
    """`euler_rates` inverts the step: stepping from rest with its accelerations gives back every
    posture (to rounding), where the curve's own rates drift by O(dt)."""
    from sfcore.integration import euler_rates

    dt, t = 1e-3, np.arange(300) * 1e-3
    q = np.stack([np.sin(3 * t) ** 2, 0.5 * t**3 - t**2], axis=1)
    v, a = euler_rates(q, dt)
    assert np.all(v[0] == 0.0) and np.all(a[-1] == 0.0)
    qk, vk = q[0].copy(), v[0].copy()
    for k in range(len(t) - 1):
        qk, vk = euler_step(qk, vk, a[k], dt)
        np.testing.assert_allclose(qk, q[k + 1], atol=1e-12)
    # and they are the curve's rates to first order in dt (backward and central differences)
    np.testing.assert_allclose(v[1:, 1], 1.5 * t[1:] ** 2 - 2 * t[1:], atol=2 * dt)
    np.testing.assert_allclose(a[1:-1, 1], 3 * t[1:-1] - 2, atol=1e-9 + 3 * dt)
