"""The linearised model (sfcore.linearization): eq. (5)'s blocks, against finite differences of the dynamics."""

import numpy as np

import sfcore


def test_linear_model_blocks(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    a_mat, b_mat, c_mat = sfcore.linearize(ur5, q)
    n = ur5.n
    m_inv = np.linalg.inv(ur5.mass(q))
    assert a_mat.shape == (2 * n, 2 * n) and b_mat.shape == (2 * n, n) and c_mat.shape == (3, 2 * n)
    np.testing.assert_array_equal(a_mat[:n, :n], 0)
    np.testing.assert_array_equal(a_mat[:n, n:], np.eye(n))
    np.testing.assert_allclose(a_mat[n:, :n], -m_inv @ ur5.gravity_jacobian(q), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(b_mat[n:], m_inv, atol=1e-10)
    np.testing.assert_allclose(c_mat[:, :n], ur5.jacobian(q), atol=1e-14)  # two Pinocchio paths
    np.testing.assert_array_equal(c_mat[:, n:], 0)


def test_linear_model_matches_finite_differences_of_the_dynamics(ur5, rng):
    """A at rest is the Jacobian of (q, v) -> (v, ABA(q, v, tau_e)) with tau_e = g(q_e)."""
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    tau_e = ur5.gravity(q)
    a_mat, b_mat, _ = sfcore.linearize(ur5, q)
    eps = 1e-6
    zero = np.zeros(ur5.n)
    for j in range(ur5.n):
        e = np.eye(ur5.n)[j]
        d_q = (ur5.forward_dynamics(q + eps * e, zero, tau_e) - ur5.forward_dynamics(q - eps * e, zero, tau_e))
        np.testing.assert_allclose(a_mat[ur5.n:, j], d_q / (2 * eps), rtol=1e-5, atol=1e-4)
        d_tau = ur5.forward_dynamics(q, zero, tau_e + eps * e) - ur5.forward_dynamics(q, zero, tau_e - eps * e)
        np.testing.assert_allclose(b_mat[ur5.n:, j], d_tau / (2 * eps), rtol=1e-6, atol=1e-6)
