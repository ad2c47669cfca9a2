"""The output Gramian (sfcore.gramian): the modal form against Van Loan's exponential, the closed
form of a horizontal arm, and its direction's sign."""

import numpy as np
import pytest

import sfcore


@pytest.mark.parametrize("name", ["sr402dd", "ur5", "panda", "kinova", "xarm7", "double_pendulum"])
def test_modal_gramian_matches_van_loan(name, rng):
    """The planner's Gramian (closed modal form, quadrature) against Van Loan's block exponential."""
    from sfcore.gramian import gramian, output_gramian
    from sfcore.linearization import linear_model, posture_terms

    arm = sfcore.Arm.from_example(name)
    for _ in range(10):
        terms = posture_terms(arm, arm.q_home + rng.uniform(-1, 1, arm.n))
        for horizon in (0.01, 0.1, 0.5):
            reference = output_gramian(linear_model(terms), horizon)
            np.testing.assert_allclose(gramian(terms, horizon), reference, rtol=0, atol=1e-10 * np.abs(reference).max())


def test_a_horizontal_arm_s_gramian_is_t_cubed_over_three_j_minv_squared(sr402dd):
    """G = 0: the impulse response is s J M^-1, so W(T) = T^3 / 3 J M^-1 M^-T J^T (closed form)."""
    from sfcore.gramian import gramian
    from sfcore.linearization import posture_terms

    q = sr402dd.q_home
    jm = sr402dd.jacobian(q) @ np.linalg.inv(sr402dd.mass(q))
    np.testing.assert_allclose(gramian(posture_terms(sr402dd, q), 0.2), 0.2**3 / 3 * jm @ jm.T, rtol=1e-10)


def test_the_gramian_direction_has_its_largest_entry_positive(ur5, rng):
    from sfcore.gramian import gramian_direction

    for _ in range(5):
        u = gramian_direction(ur5, ur5.q_home + rng.uniform(-0.5, 0.5, ur5.n))
        assert u[np.argmax(np.abs(u))] > 0 and abs(np.linalg.norm(u) - 1) < 1e-12


def test_the_old_import_path_still_works():
    from sfcore import controllability, gramian

    assert controllability.output_gramian is gramian.output_gramian and controllability.gramian is gramian.gramian


def test_a_bad_horizon_is_refused(sr402dd):
    from sfcore.gramian import gramian
    from sfcore.linearization import posture_terms

    with pytest.raises(sfcore.InvalidInputError, match="horizon"):
        gramian(posture_terms(sr402dd, sr402dd.q_home), -1.0)
