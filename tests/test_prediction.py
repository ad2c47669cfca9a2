"""Covariance propagation, Gramians and predicted batting averages, against Monte Carlo."""

import numpy as np
import pytest
from conftest import PAPER

import sfcore
from sfcore.controllability import gramian_direction, output_gramian
from sfcore.linearization import linearize
from sfcore.prediction import (
    predicted_hit_probability,
    predicted_miss_probability,
    propagate_covariance,
)


def test_aba_derivatives_match_finite_differences(ur5, rng):
    q, v, tau = ur5.q_home + rng.normal(0, 0.2, 6), rng.normal(0, 1, 6), rng.normal(0, 5, 6)
    da_dq, da_dv, m_inv = ur5.forward_dynamics_derivatives(q, v, tau)
    eps = 1e-6
    for j, e in enumerate(np.eye(6)):
        np.testing.assert_allclose(da_dq[:, j], (ur5.forward_dynamics(q + eps * e, v, tau)
                                                 - ur5.forward_dynamics(q - eps * e, v, tau)) / (2 * eps), atol=1e-4)
        np.testing.assert_allclose(da_dv[:, j], (ur5.forward_dynamics(q, v + eps * e, tau)
                                                 - ur5.forward_dynamics(q, v - eps * e, tau)) / (2 * eps), atol=1e-5)
    np.testing.assert_allclose(m_inv, np.linalg.inv(ur5.mass(q)), atol=1e-9)


def test_linear_propagation_is_exact_for_small_noise(sr402dd, line):
    """At tiny noise the nonlinear dynamics are linear: sample and prediction agree to sampling error."""
    variance = 1e-6
    rollouts = sfcore.monte_carlo(sr402dd, line, variance, 4000, seed=1)
    predicted = propagate_covariance(sr402dd, line, variance)
    for k in line.index_at([0.1, 0.2, 0.3, 0.4]):
        sample = np.cov((rollouts.p[:, k] - line.p[k]).T)
        np.testing.assert_allclose(predicted.covariance[k], sample, rtol=0.08, atol=0.08 * np.abs(sample).max())


def test_held_noise_is_modelled(sr402dd, line):
    fast = propagate_covariance(sr402dd, line, 9.0)
    slow = propagate_covariance(sr402dd, line, 9.0, period=5e-3)
    mc = sfcore.monte_carlo(sr402dd, line, 9.0, 2000, seed=2, period=5e-3)
    k = line.index_at(0.3)[0]
    major_mc = np.linalg.eigvalsh(np.cov((mc.p[:, k] - line.p[k]).T))[-1]
    assert np.linalg.eigvalsh(slow.covariance[k])[-1] == pytest.approx(major_mc, rel=0.15)
    assert np.linalg.eigvalsh(slow.covariance[k])[-1] > 3 * np.linalg.eigvalsh(fast.covariance[k])[-1]


def test_unscented_on_a_case_it_was_not_tuned_on(ur5):
    start = ur5.position(ur5.q_home)
    line = sfcore.plan_straight_line(ur5, start, start + np.array([0.1, 0.1, -0.05]), 0.4)
    mc = sfcore.monte_carlo(ur5, line, 1.0, 2000, seed=3)
    predicted = propagate_covariance(ur5, line, 1.0, method="unscented")
    for k in line.index_at([0.1, 0.2, 0.3, 0.4]):
        sample = np.linalg.eigvalsh(np.cov((mc.p[:, k] - line.p[k]).T))
        pred = np.linalg.eigvalsh(predicted.covariance[k])
        np.testing.assert_allclose(pred[-1], sample[-1], rtol=0.15)


def test_gramian_of_a_horizontal_arm_points_along_u1(sr402dd, rng):
    for _ in range(5):
        q = np.array([rng.uniform(-1, 1), -rng.uniform(0.3, 2.5)])
        lin = linearize(sr402dd, q)
        horizon = 0.2
        jm = sr402dd.jacobian(q) @ np.linalg.inv(sr402dd.mass(q))
        np.testing.assert_allclose(output_gramian(lin, horizon), horizon**3 / 3 * jm @ jm.T, rtol=1e-8)
        u1 = sfcore.output_controllability(sr402dd, q).u1
        assert sfcore.line_angle(gramian_direction(sr402dd, q, horizon), u1) < 1e-6


def test_gramian_under_gravity_matches_quadrature(ur5):
    lin = linearize(ur5, ur5.q_home)
    from scipy.integrate import quad_vec
    from scipy.linalg import expm

    horizon = 0.05
    a_mat, b_mat, c_mat = lin
    integrand = lambda s: c_mat @ expm(a_mat * s) @ b_mat @ b_mat.T @ expm(a_mat.T * s) @ c_mat.T  # noqa: E731
    numeric, _ = quad_vec(integrand, 0.0, horizon, epsrel=1e-10)
    np.testing.assert_allclose(output_gramian(lin, horizon), numeric, rtol=1e-6)
    # unlike N, whose largest block dominates, the Gramian stays of the size of J M^-1 over short horizons
    oc = sfcore.output_controllability(ur5, ur5.q_home)
    assert np.linalg.eigvalsh(output_gramian(lin, horizon))[-1] < 1e-3 * oc.sigma1**2


def test_hit_and_miss_probabilities_are_complementary(sr402dd, plan):
    prediction = propagate_covariance(sr402dd, plan, 25.0)
    major, minor, axis = prediction.principal()
    k = plan.index_at(0.1)[0]
    np.testing.assert_allclose(major[k] ** 2, np.linalg.eigvalsh(prediction.covariance[k])[-1])
    assert np.all(major >= minor) and axis.shape == (plan.n_samples, 2)
    hit = predicted_hit_probability(plan, prediction, PAPER.ph, PAPER.hit_radius)
    miss = predicted_miss_probability(plan, prediction, PAPER.ph, PAPER.hit_radius)
    assert hit + miss == pytest.approx(1.0)
    assert 0 < miss < 1e-3


def test_3d_hit_probability(ur5):
    start = ur5.position(ur5.q_home)
    target = start + np.array([0.1, 0.15, -0.05])
    plan = sfcore.plan_potential_field(ur5, target, q0=ur5.q_home)
    prediction = propagate_covariance(ur5, plan, 1.0)
    predicted = predicted_hit_probability(plan, prediction, target, 0.008)
    mc = sfcore.monte_carlo(ur5, plan, 1.0, 1000, seed=0).hit_rate(target, 0.008)
    assert abs(predicted - mc.rate) < 0.1


def test_bad_prediction_inputs(sr402dd, line):
    with pytest.raises(sfcore.InvalidInputError, match="method"):
        propagate_covariance(sr402dd, line, 1.0, method="exact")
    with pytest.raises(sfcore.InvalidInputError, match="kappa"):
        propagate_covariance(sr402dd, line, 1.0, method="unscented", kappa=-7)
    with pytest.raises(sfcore.InvalidInputError, match="horizon"):
        output_gramian(linearize(sr402dd, line.q[0]), 0.0)


@pytest.mark.parametrize("direction", ["gramian", "propagated"])
def test_planner_directions(sr402dd, plan, direction):
    other = sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, direction=direction)
    assert other.status == "ok"
    # for a horizontal arm the three directions are (nearly) u_N1, so the plans (nearly) coincide
    np.testing.assert_allclose(other.p[: plan.n_samples], plan.p[: other.n_samples], atol=1e-5)
    with pytest.raises(sfcore.InvalidInputError, match="direction"):
        sfcore.plan_potential_field(sr402dd, PAPER.ph, start=PAPER.p0, direction="up")


def test_under_gravity_the_gramian_not_N_predicts_the_error_direction(ur5):
    """The UR5 held at rest by gravity compensation, under torque noise: after 50 ms the error
    runs along the Gramian's direction for that horizon; eq. (7)'s u_N1 is dominated by the
    highest power of M^-1 G and points elsewhere."""
    steps = 50
    q = np.repeat(ur5.q_home[None], steps + 1, axis=0)
    zeros = np.zeros_like(q)
    tau = np.repeat(ur5.gravity(ur5.q_home)[None], steps + 1, axis=0)
    p = np.repeat(ur5.position(ur5.q_home)[None], steps + 1, axis=0)
    rest = sfcore.Trajectory(t=np.arange(steps + 1) * 1e-3, q=q, v=zeros, a=zeros, tau=tau, p=p,
                             p_dot=np.zeros_like(p), dt=1e-3, source="rest")
    mc = sfcore.monte_carlo(ur5, rest, 1.0, 2000, seed=4)
    axis = np.linalg.eigh(np.cov((mc.p[:, -1] - p[-1]).T))[1][:, -1]
    gramian = gramian_direction(ur5, ur5.q_home, horizon=0.05)
    u1 = sfcore.output_controllability(ur5, ur5.q_home).u1
    assert sfcore.line_angle(axis, gramian) < 3.0
    assert sfcore.line_angle(axis, u1) > 30.0
