"""The hit of a Gaussian offset across the path (sfcore.gaussian_disc): closed forms, sampling,
and a diverged prediction refused by name."""

import numpy as np
import pytest

from sfcore import InvalidInputError
from sfcore.gaussian_disc import gaussian_hit_probability, gaussian_radius


def test_gaussian_radius_matches_the_closed_forms_and_sampling():
    assert gaussian_radius([[4.0]]) == pytest.approx(2.0 * 1.959963984540054, rel=1e-12)
    # a circular Gaussian: r95 = sigma sqrt(-2 ln 0.05)
    assert gaussian_radius(np.eye(2) * 9.0) == pytest.approx(3.0 * np.sqrt(-2 * np.log(0.05)), rel=1e-5)
    # a flat one tends to the 1-D radius of its major axis
    assert gaussian_radius(np.diag([1.0, 1e-12])) == pytest.approx(1.959963984540054, rel=1e-5)
    cov = np.array([[2.0, 0.5], [0.5, 1.0]])
    draws = np.random.default_rng(0).multivariate_normal(np.zeros(2), cov, size=400_000)
    assert gaussian_radius(cov) == pytest.approx(np.quantile(np.linalg.norm(draws, axis=1), 0.95), rel=5e-3)
    assert gaussian_radius(cov, 0.5) == pytest.approx(np.quantile(np.linalg.norm(draws, axis=1), 0.5), rel=5e-3)


def test_the_probability_and_the_radius_are_inverse_and_the_probability_is_the_sampled_one():
    cov = np.array([[3.0, -0.4], [-0.4, 0.5]]) * 1e-6
    r = gaussian_radius(cov, 0.8)
    assert gaussian_hit_probability(cov, r) == pytest.approx(0.8, abs=1e-9)
    draws = np.random.default_rng(1).multivariate_normal(np.zeros(2), cov, size=400_000)
    assert gaussian_hit_probability(cov, 1e-3) == pytest.approx(np.mean(np.linalg.norm(draws, axis=1) < 1e-3),
                                                                abs=3e-3)
    assert gaussian_hit_probability([[0.0]], 1e-3) == 1.0 and gaussian_radius(np.zeros((2, 2))) == 0.0


def test_a_prediction_that_diverged_is_a_named_error_not_a_nan():
    """An unstable open loop over a long motion can make the linear prediction overflow; the
    radius then says so (the optimiser scores it as no candidate) instead of a NaN to brentq."""
    with pytest.raises(InvalidInputError, match="diverged"):
        gaussian_radius(np.array([[np.nan, 0.0], [0.0, 1.0]]))
    with pytest.raises(InvalidInputError, match="diverged"):
        gaussian_hit_probability(np.array([[np.inf]]), 0.01)


@pytest.mark.parametrize("tangent", [[0.3, -2.0], [1.0, 0.0, 0.0], [0.2, -0.5, 0.9], [-1.0, -1.0, 1.0]])
def test_the_basis_across_the_path_is_orthonormal_and_across_the_tangent(tangent):
    from sfcore.gaussian_disc import across_path_basis

    basis = across_path_basis(tangent)
    m = len(tangent)
    assert basis.shape == (m, m - 1)
    np.testing.assert_allclose(basis.T @ basis, np.eye(m - 1), atol=1e-14)
    np.testing.assert_allclose(np.asarray(tangent) @ basis, 0.0, atol=1e-14)
    # the radius does not depend on which basis of the plane: the SVD's gives the same r95
    cov = np.diag(np.arange(1.0, m + 1)) * 1e-6 + 2e-7
    t = np.asarray(tangent) / np.linalg.norm(tangent)
    svd = np.linalg.svd(np.eye(m) - np.outer(t, t))[0][:, : m - 1]
    assert gaussian_radius(basis.T @ cov @ basis) == pytest.approx(gaussian_radius(svd.T @ cov @ svd), rel=1e-9)
