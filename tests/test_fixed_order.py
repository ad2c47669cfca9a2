"""The fixed-order products and inverses: equal to numpy's (BLAS's) to rounding, and the same to
the bit under another BLAS kernel and thread count, which numpy's are not."""

import hashlib
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from sfcore import fixed_order

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("shape_a, shape_b", [((3, 3), (3, 3)), ((6, 6), (6,)), ((4,), (4, 5)), ((2, 5, 7), (2, 7, 3)),
                                              ((7,), (7,))])
def test_matmul_is_numpys_to_rounding(shape_a, shape_b):
    a, b = RNG.normal(size=shape_a), RNG.normal(size=shape_b)
    np.testing.assert_allclose(fixed_order.matmul(a, b), a @ b, rtol=1e-13, atol=1e-13)


def test_the_compiled_products_are_numpys_to_rounding():
    a, b, c = RNG.normal(size=(5, 9)), RNG.normal(size=(9, 4)), RNG.normal(size=(4, 9))
    np.testing.assert_allclose(fixed_order.product(a, b), a @ b, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(fixed_order.product_transposed(a, c), a @ c.T, rtol=1e-13, atol=1e-13)
    out = np.full((5, 4), np.nan)
    fixed_order.product_into(a, b, out)
    np.testing.assert_allclose(out, a @ b, rtol=1e-13, atol=1e-13)


def test_the_inverse_and_solve_are_numpys_to_rounding():
    a = RNG.normal(size=(3, 6, 6)) + 6 * np.eye(6)  # well conditioned, pivots needed (no symmetry)
    np.testing.assert_allclose(fixed_order.inverse(a), np.linalg.inv(a), rtol=1e-11, atol=1e-13)
    permutation = np.eye(4)[[2, 0, 3, 1]]  # a zero first pivot: partial pivoting swaps rows
    np.testing.assert_array_equal(fixed_order.inverse(permutation), permutation.T)
    b = RNG.normal(size=6)
    np.testing.assert_allclose(fixed_order.solve(a[0], b), np.linalg.solve(a[0], b), rtol=1e-11)


def test_a_singular_or_non_square_matrix_is_refused():
    with pytest.raises(np.linalg.LinAlgError, match="singular"):
        fixed_order.inverse(np.array([[1.0, 2.0], [2.0, 4.0]]))
    with pytest.raises(ValueError, match="square"):
        fixed_order.inverse(np.ones((2, 3)))


def test_norm_is_the_euclidean_norm():
    assert fixed_order.norm(np.array([3.0, 4.0, 12.0])) == 13.0
    assert fixed_order.norm(np.zeros(3)) == 0.0


def test_power_is_libms_pow_and_the_time_laws_use_it():
    """``power`` is the C library's ``pow`` elementwise (numpy's ``**`` of an array is SVML's on
    AVX-512, whose last bit differs between Intel's and AMD's CPUs); the minimum-jerk law's samples
    are its powers of ``t / T``, bit for bit."""
    import math

    from sfcore.planning.straight_line import minimum_jerk

    x = RNG.uniform(0.0, 1.0, size=(40, 3))
    for k in (3, 4, 5, 1.5):
        out = fixed_order.power(x, k)
        assert out.shape == x.shape
        assert np.array_equal(out, np.reshape([math.pow(v, k) for v in x.ravel()], x.shape))
    t, s, _, _ = minimum_jerk(0.169, 0.001)
    tau = [float(v) / 0.169 for v in t]
    assert np.array_equal(s, [10 * math.pow(v, 3) - 15 * math.pow(v, 4) + 6 * math.pow(v, 5) for v in tau])


_DIGEST = """
import hashlib, numpy as np
from sfcore import fixed_order
rng = np.random.default_rng(3)
a, b = rng.normal(size=(12, 14, 14)), rng.normal(size=(12, 14, 14))
parts = [fixed_order.matmul(a, b), fixed_order.inverse(a + 5 * np.eye(14)), fixed_order.product(a[0], b[0]),
         *fixed_order.symmetric_eigen(a[1] + a[1].T)]
print(hashlib.sha1(b"".join(np.ascontiguousarray(p).tobytes() for p in parts)).hexdigest())
"""


def test_the_products_are_the_same_to_the_bit_under_another_blas_kernel():
    """Under ``OPENBLAS_CORETYPE=Sandybridge`` (no fused multiply-add) and one thread, the bits
    are the default kernel's; numpy's ``@`` of the same matrices is checked to differ, or the
    test would not tell."""
    env = {**os.environ, "OPENBLAS_CORETYPE": "Sandybridge", "OPENBLAS_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1"}
    other = subprocess.run([sys.executable, "-c", _DIGEST], env=env, capture_output=True, text=True, check=True)
    here = subprocess.run([sys.executable, "-c", _DIGEST], capture_output=True, text=True, check=True)
    assert other.stdout.strip() == here.stdout.strip()
    blas = _DIGEST.replace("fixed_order.matmul(a, b)", "a @ b").replace("fixed_order.inverse(", "np.linalg.inv(")
    blas_other = subprocess.run([sys.executable, "-c", blas], env=env, capture_output=True, text=True, check=True)
    blas_here = subprocess.run([sys.executable, "-c", blas], capture_output=True, text=True, check=True)
    if os.environ.get("OPENBLAS_CORETYPE", "").lower() != "sandybridge":  # else both runs use one kernel
        assert blas_other.stdout.strip() != blas_here.stdout.strip()


def test_the_compiled_product_is_callable_from_compiled_code():
    @numba.njit
    def twice(a):
        return fixed_order.product(a, a)

    a = RNG.normal(size=(4, 4))
    np.testing.assert_allclose(twice(a), a @ a, rtol=1e-13)
    assert hashlib.sha1(twice(a).tobytes()).hexdigest() == hashlib.sha1(fixed_order.product(a, a).tobytes()).hexdigest()


def test_the_compiled_cholesky_solve_is_lapacks_and_refuses_a_matrix_that_is_not_positive_definite():
    import numba

    from sfcore.fixed_order import cholesky_into, cholesky_solve_into

    @numba.njit
    def solve(a, b, tolerance):
        low = np.zeros_like(a)
        out = np.empty(a.shape[0])
        if not cholesky_into(a, low, tolerance):
            return False, low, out
        cholesky_solve_into(low, b, out)
        return True, low, out

    rng = np.random.default_rng(3)
    for k in (1, 3, 7):
        g = rng.normal(size=(k, k))
        a, b = g @ g.T + k * np.eye(k), rng.normal(size=k)
        ok, low, x = solve(a, b, 1e-14)
        assert ok
        np.testing.assert_allclose(low, np.linalg.cholesky(a), rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12)
    assert not solve(np.array([[1.0, 2.0], [2.0, 1.0]]), np.ones(2), 0.0)[0]  # eigenvalues 3 and -1


def test_the_semidefinite_root_reproduces_a_rank_deficient_covariance(rng):
    """`psd_root`: L L^T = cov for a covariance of rank 3 in 6 (a zero column where a pivot
    vanishes), lower triangular, and the Cholesky factor where cov is definite."""
    from sfcore.fixed_order import psd_root

    factor = rng.normal(size=(6, 3))
    cov = factor @ factor.T
    low = psd_root(cov)
    np.testing.assert_allclose(low @ low.T, cov, atol=1e-12 * np.abs(cov).max())
    assert np.all(np.triu(low, 1) == 0.0)
    definite = cov + np.eye(6)
    np.testing.assert_allclose(psd_root(definite), np.linalg.cholesky(definite), rtol=1e-12, atol=1e-14)
    assert np.all(psd_root(np.zeros((4, 4))) == 0.0)


@pytest.mark.parametrize("size", [1, 2, 3, 6, 7, 12])
def test_the_symmetric_eigenproblem_is_lapacks_to_rounding(size, rng):
    """Against ``numpy.linalg.eigh`` over twelve decades of scale, definite and indefinite:
    the eigenvalues to 1e-14 of the largest, ``A V = V diag(w)`` and ``Vᵀ V = I`` to rounding."""
    for trial in range(60):
        x = rng.normal(size=(size, size)) * 10 ** rng.uniform(-6, 6)
        a = x @ x.T if trial % 2 else x + x.T
        w, vectors = fixed_order.symmetric_eigen(a)
        scale = np.abs(np.linalg.eigvalsh(a)).max()
        np.testing.assert_allclose(w, np.linalg.eigvalsh(a), rtol=0, atol=1e-14 * scale)
        np.testing.assert_allclose(a @ vectors, vectors * w, rtol=0, atol=1e-13 * scale)
        np.testing.assert_allclose(vectors.T @ vectors, np.eye(size), rtol=0, atol=1e-13)


def test_the_symmetric_eigenproblem_of_a_diagonal_with_ties_keeps_the_order():
    """Nothing to rotate: the eigenvectors are the unit vectors, a tie in the lower index first."""
    w, vectors = fixed_order.symmetric_eigen(np.diag([2.0, 1.0, 2.0]))
    np.testing.assert_array_equal(w, [1.0, 2.0, 2.0])
    np.testing.assert_array_equal(vectors, np.eye(3)[:, [1, 0, 2]])
