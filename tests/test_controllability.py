"""Linearised model (eq. 5) and output controllability (eq. 7-10)."""

import warnings

import numpy as np
import pytest

import sfcore
from sfcore.controllability import controllability_blocks
from sfcore.exceptions import SingularPostureWarning


def test_sr402dd_N_is_J_Minv_block(sr402dd, rng):
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        q[1] = -abs(q[1]) - 0.1
        oc = sfcore.output_controllability(sr402dd, q)
        jm = sr402dd.jacobian(q) @ np.linalg.inv(sr402dd.mass(q))
        assert oc.N.shape == (2, 8)
        blocks = oc.N.reshape(2, 4, 2).transpose(1, 0, 2)
        np.testing.assert_array_equal(blocks[0], 0)
        np.testing.assert_allclose(blocks[1], jm, atol=1e-13)
        np.testing.assert_array_equal(blocks[2], 0)
        np.testing.assert_array_equal(blocks[3], 0)
        u, s, _ = np.linalg.svd(jm)
        np.testing.assert_allclose(oc.S, s, rtol=1e-12)
        assert abs(abs(u[:, 0] @ oc.u1) - 1) < 1e-12
        assert oc.rank == 2 and oc.full_rank


def test_vertical_arm_N_matches_explicit_loop(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    a_mat, b_mat, c_mat = sfcore.linearize(ur5, q)
    explicit = np.hstack([c_mat @ np.linalg.matrix_power(a_mat, k) @ b_mat for k in range(2 * ur5.n)])
    oc = sfcore.output_controllability(ur5, q)
    assert oc.N.shape == (3, 2 * ur5.n**2)
    np.testing.assert_allclose(oc.N, explicit, rtol=1e-10, atol=1e-10 * np.abs(explicit).max())
    # Eq. (7): the odd blocks are J (-M^-1 G)^j M^-1, the even ones vanish.
    m_inv = np.linalg.inv(ur5.mass(q))
    k_mat = -m_inv @ ur5.gravity_jacobian(q)
    blocks = controllability_blocks(sfcore.linearize(ur5, q))
    for j in range(ur5.n):
        np.testing.assert_array_equal(blocks[2 * j], 0)
        expected = ur5.jacobian(q) @ np.linalg.matrix_power(k_mat, j) @ m_inv
        np.testing.assert_allclose(blocks[2 * j + 1], expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


def test_svd_reconstructs_N_and_sign_is_deterministic(ur5, rng):
    q = rng.uniform(-np.pi, np.pi, ur5.n)
    oc = sfcore.output_controllability(ur5, q)
    np.testing.assert_allclose(oc.U @ np.diag(oc.S) @ oc.Vt, oc.N, atol=1e-9 * oc.sigma1)
    assert np.all(np.diff(oc.S) <= 0)
    for col in oc.U.T:
        assert col[np.argmax(np.abs(col))] > 0
    np.testing.assert_allclose(np.linalg.norm(oc.u1), 1.0)


def test_block_normalized_is_a_different_option(ur5):
    q = ur5.q_home
    raw = sfcore.output_controllability(ur5, q)
    norm = sfcore.output_controllability(ur5, q, block_normalized=True)
    blocks = norm.N.reshape(3, 2 * ur5.n, ur5.n).transpose(1, 0, 2)
    np.testing.assert_allclose(np.linalg.norm(blocks[1::2], axis=(1, 2)), 1.0)
    assert raw.sigma1 > 1e3 * norm.sigma1  # the highest powers of M^-1 G dominate eq. (7)


def test_singular_posture_is_flagged(sr402dd):
    stretched = np.array([0.3, 0.0])  # theta2 = 0: J loses rank
    with pytest.warns(sfcore.exceptions.SingularPostureWarning, match="rank 1"):
        oc = sfcore.output_controllability(sr402dd, stretched)
    assert oc.rank == 1 and not oc.full_rank
    with pytest.raises(sfcore.exceptions.SingularPostureError):
        sfcore.output_controllability(sr402dd, stretched, on_singular="raise")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sfcore.output_controllability(sr402dd, stretched, on_singular="ignore")


def test_along_path_matches_pointwise(ur5, rng):
    q_path = ur5.q_home + rng.normal(0, 0.2, (7, ur5.n))
    path = sfcore.output_controllability_along(ur5, q_path)
    assert path.N.shape == (7, 3, 72) and path.u1.shape == (7, 3) and path.S.shape == (7, 3)
    for k, q in enumerate(q_path):
        oc = sfcore.output_controllability(ur5, q)
        np.testing.assert_allclose(path.u1[k], oc.u1, atol=1e-10)
        np.testing.assert_allclose(path.S[k], oc.S, rtol=1e-10)
        assert path.rank[k] == oc.rank


def test_fast_n_direction_is_u_n1(rng):
    from sfcore.controllability import error_direction

    for name in ("sr402dd", "ur5", "panda"):
        arm = sfcore.Arm.from_example(name)
        for _ in range(10):
            q = arm.q_home + rng.uniform(-1, 1, arm.n)
            for normalized in (False, True):
                oc = sfcore.output_controllability(arm, q, block_normalized=normalized, on_singular="ignore")
                np.testing.assert_allclose(error_direction(arm, q, "N", block_normalized=normalized), oc.u1, atol=1e-10)


def test_error_direction_refuses_an_unknown_source(ur5):
    from sfcore.controllability import error_direction

    with pytest.raises(sfcore.InvalidInputError, match="gramian"):
        error_direction(ur5, ur5.q_home, "covariance")
    with pytest.raises(sfcore.InvalidInputError, match="horizon"):
        error_direction(ur5, ur5.q_home, "gramian", gramian_horizon=float("nan"))


def test_a_planar_arm_loaded_in_three_axes_is_told_which_axes_it_moves_in():
    """Issue 32: the SR-402DD with the default axes="xyz" warned of "a singular posture"; its
    Jacobian has rank 2 at every posture, and the warning now names axes='xy'."""
    arm = sfcore.Arm.from_example("sr402dd", axes="xyz")
    with pytest.warns(SingularPostureWarning, match=r"moves in a plane.*axes='xy'"):
        sfcore.output_controllability(arm, arm.q_home)


def test_a_singular_posture_of_a_spatial_arm_is_still_called_one(sr402dd):
    with pytest.warns(SingularPostureWarning, match="a singular posture"):
        sfcore.output_controllability(sr402dd, np.array([0.3, 0.0]))  # stretched: rank 1
