"""The compiled covariance recursions (sfcore.covariance): the closed-loop recursion with no gain is
the open-loop one; a time-invariant loop is the discrete Lyapunov recursion; the signal-dependent
channel adds c^2 tau^2 to the variance."""

import numpy as np

from sfcore.covariance import closed_loop_covariance, open_loop_covariance


def test_the_closed_loop_recursion_without_gains_is_the_open_loop_one(rng):
    n, steps, dt = 2, 60, 1e-3
    da_dq, da_dv = rng.normal(0, 3, (steps, n, n)), rng.normal(0, 1, (steps, n, n))
    m_inv = np.repeat(np.array([[2.0, 0.3], [0.3, 1.0]])[None], steps, axis=0)
    jac = rng.normal(0, 1, (steps + 1, 2, n))
    variance = np.array([4.0, 9.0])
    eye = np.eye(n)
    a_mat = np.zeros((steps, 2 * n, 2 * n))
    a_mat[:, n:, :n] = dt * da_dq
    a_mat[:, n:, n:] = eye + dt * da_dv
    a_mat[:, :n, :n] = eye + dt * a_mat[:, n:, :n]
    a_mat[:, :n, n:] = dt * eye + dt * dt * da_dv
    b_mat = np.concatenate([dt * dt * m_inv, dt * m_inv], axis=1)
    for hold in (1, 3):
        open_state, open_out = open_loop_covariance(da_dq, da_dv, m_inv, jac, variance, hold, dt, steps + 1)
        state, out, _ = closed_loop_covariance(a_mat, b_mat, np.zeros((steps, n, 2 * n)), 0, np.sqrt(variance),
                                            np.zeros(n), np.zeros((steps + 1, n)), False, hold, steps + 1, jac)
        np.testing.assert_allclose(state, open_state, rtol=1e-9, atol=1e-12 * np.abs(open_state).max())
        np.testing.assert_allclose(out, open_out, rtol=1e-9, atol=1e-12 * np.abs(open_out).max())
        # a floor of 0 and a torque fraction c on a constant torque tau: the variance c^2 tau^2
        tau = np.tile([2.0, 3.0], (steps + 1, 1))
        signal, _, _ = closed_loop_covariance(a_mat, b_mat, np.zeros((steps, n, 2 * n)), 0, np.zeros(n),
                                           np.sqrt(variance) / tau[0], tau, True, hold, steps + 1, jac)
        np.testing.assert_allclose(signal, open_state, rtol=1e-9, atol=1e-12 * np.abs(open_state).max())


def test_a_time_invariant_loop_is_the_discrete_lyapunov_recursion(rng):
    s, n, steps = 4, 2, 40
    a = np.array([[0.99, 0.01, 0, 0], [0, 0.98, 0.01, 0], [0, 0, 0.97, 0.02], [0.01, 0, 0, 0.96]])
    b = rng.normal(0, 0.1, (s, n))
    k = rng.normal(0, 0.5, (n, s))
    jac = np.tile(np.eye(n), (steps + 1, 1, 1))
    state, _, _ = closed_loop_covariance(np.repeat(a[None], steps, 0), np.repeat(b[None], steps, 0),
                                      np.repeat(k[None], steps, 0), 0, np.array([1.0, 2.0]), np.zeros(n),
                                      np.zeros((steps + 1, n)), False, 1, steps + 1, jac)
    closed, expected = a - b @ k, np.zeros((s, s))
    for step in range(steps):
        expected = closed @ expected @ closed.T + b @ np.diag([1.0, 4.0]) @ b.T
        np.testing.assert_allclose(state[step + 1], expected, rtol=1e-10, atol=1e-14)


def test_the_closed_loop_mean_is_the_delayed_loop_stepped_by_hand(rng):
    """`closed_loop_mean`: the noise-free loop x_{k+1} = A x_k - B K x_{k-d} + r_k from zero,
    and the stacked (x_first, ..., x_{first-d}) it returns, against a plain loop."""
    from sfcore.covariance import closed_loop_mean

    s, n, steps, delay, first = 4, 2, 30, 2, 17
    a_mat = np.eye(s) + rng.normal(0, 0.05, (steps, s, s))
    b_mat = rng.normal(0, 0.1, (steps, s, n))
    gains = rng.normal(0, 0.5, (steps, n, s))
    residual = rng.normal(0, 1e-3, (steps, s))
    path = [np.zeros(s)]
    for k in range(first):
        command = -gains[k - delay] @ path[k - delay] if k >= delay else np.zeros(n)
        path.append(a_mat[k] @ path[k] + b_mat[k] @ command + residual[k])
    expected = np.concatenate([path[first - i] for i in range(delay + 1)])
    np.testing.assert_allclose(closed_loop_mean(a_mat, b_mat, gains, delay, residual, first), expected,
                               rtol=1e-12, atol=1e-15)
    assert np.all(closed_loop_mean(a_mat, b_mat, gains, delay, residual, 0) == 0.0)
