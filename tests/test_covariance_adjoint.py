"""The covariance recursion's adjoint (sfcore.covariance_adjoint): its forward pass against the
prediction's own recursions, its weights against central differences of a scalar of the
covariances on random steps, with and without the noise's command share and its feedback term.
"""

import numpy as np
import pytest

from sfcore.covariance import closed_loop_covariance
from sfcore.covariance_adjoint import noise_backward, noise_forward, swapped_differences


def _system(rng, count=7, n=2):
    s = 2 * n
    a_mat = np.eye(s) + 0.1 * rng.normal(size=(count, s, s))
    b_mat = 0.1 * rng.normal(size=(count, s, n))
    gains = rng.normal(size=(count, n, s))
    floor = np.array([0.3, 0.5])[:n]
    share = np.array([0.2, 0.1])[:n]
    tau = rng.normal(size=(count, n))
    weights = rng.normal(size=(count + 1, s, s))
    return a_mat, b_mat, gains, floor, share, tau, weights + weights.transpose(0, 2, 1)


def _objective(a_mat, b_mat, gains, floor, share, tau, weights, signal, hold):
    _, hat, last, _ = noise_forward(a_mat, b_mat, gains, floor, share, tau, signal, hold)
    s = a_mat.shape[1]
    states = np.concatenate([hat[:, :s, :s], last[None, :s, :s]])
    return float(np.sum(weights * states))


@pytest.mark.parametrize("signal, hold", [(False, 1), (True, 1), (True, 3)])
def test_the_forward_pass_is_the_closed_loops_recursion(rng, signal, hold):
    a_mat, b_mat, gains, floor, share, tau, _ = _system(rng)
    gains = np.zeros_like(gains)  # feed-forward: closed_loop_covariance with no feedback, no delay
    _, hat, last, _ = noise_forward(a_mat, b_mat, gains, floor, share, tau, signal, hold)
    s, count = a_mat.shape[1], a_mat.shape[0]
    jac = np.zeros((count + 1, 2, 2))
    expected, _, _ = closed_loop_covariance(a_mat, b_mat, gains, 0, floor, share, tau, signal, hold, count + 1, jac)
    found = np.concatenate([hat[:, :s, :s], last[None, :s, :s]])
    np.testing.assert_allclose(found, expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("signal, hold", [(False, 1), (True, 1), (True, 2)])
def test_the_weights_are_the_objectives_central_differences(rng, signal, hold):
    """Every input the recursion reads: A_k, B_k, the gains (through the command share's feedback
    term) and the nominal torque."""
    system = list(_system(rng))
    a_mat, b_mat, gains, floor, share, tau, weights = system
    top, hat, _, spread = noise_forward(a_mat, b_mat, gains, floor, share, tau, signal, hold)
    found = noise_backward(top, hat, spread, b_mat, gains, share, tau, signal, hold, weights)
    for index, weight in zip((0, 1, 2, 5), found):  # A, B, K, τ
        differences = np.zeros_like(weight)
        for entry in np.ndindex(weight.shape):
            moved = [x.copy() for x in system]
            h = 1e-6
            moved[index][entry] += h
            up = _objective(*moved, signal, hold)
            moved[index][entry] -= 2 * h
            down = _objective(*moved, signal, hold)
            differences[entry] = (up - down) / (2 * h)
        # the differences round at about 1e-16 of the objective over h, 1e-9
        np.testing.assert_allclose(weight, differences, rtol=1e-6, atol=1e-7 * np.abs(differences).max() + 1e-9)
        if index == 2 and not signal:
            assert np.all(weight == 0.0)  # the gains enter through the command share alone


def test_swapped_differences_are_the_mixed_partials_taken_the_other_way(rng):
    """``Σ_ij W_ij ∂(∂τ/∂q)_ij/∂q̈_c`` (moving the accelerations, in which ``∂RNEA/∂q`` is linear)
    equals the swapped form from the inertia's differences in ``q``, ``Σ_ij W_ij ∂M_ic/∂q_j``; and
    ``Σ_ij W_ij ∂(∂τ/∂q)_ij/∂q̇_c`` the one from ``∂RNEA/∂v``'s differences in ``q``."""
    import sfcore
    from sfcore.aba_derivatives import rnea_derivatives_batch

    arm = sfcore.Arm.from_example("panda")
    n, count = arm.n, 3
    q, v, a = rng.uniform(-2, 2, (count, n)), rng.normal(0, 1, (count, n)), rng.normal(0, 3, (count, n))
    weights = rng.normal(size=(count, n, n))
    dq, dv, mass, _ = rnea_derivatives_batch(arm.dynamics, q, v, a)
    h = 1e-6
    moved_q = np.repeat(q, n, axis=0) + h * np.tile(np.eye(n), (count, 1))
    by_q = rnea_derivatives_batch(arm.dynamics, moved_q, np.repeat(v, n, axis=0), np.repeat(a, n, axis=0))
    steps = np.full((count, n), h)
    swapped_a = swapped_differences(weights, mass, by_q[2].reshape(count, n, n, n), steps)
    swapped_v = swapped_differences(weights, dv, by_q[1].reshape(count, n, n, n), steps)
    for c in range(n):
        for moved, swapped in ((a, swapped_a), (v, swapped_v)):
            up, down = moved.copy(), moved.copy()
            up[:, c] += h
            down[:, c] -= h
            ends = [rnea_derivatives_batch(arm.dynamics, q, *((up, a) if moved is v else (v, up)))[0],
                    rnea_derivatives_batch(arm.dynamics, q, *((down, a) if moved is v else (v, down)))[0]]
            direct = np.einsum("kij,kij->k", weights, (ends[0] - ends[1]) / (2 * h))
            np.testing.assert_allclose(swapped[:, c], direct, rtol=1e-5, atol=1e-6 * np.abs(direct).max())
