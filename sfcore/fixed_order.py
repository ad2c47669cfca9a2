"""Small dense products, inverses and solves in a fixed order of operations, so that their last
bit does not depend on the BLAS kernel, the CPU's vector width or the thread count.

numpy's ``@`` and ``np.linalg`` (and ``@`` inside numba) call OpenBLAS, which picks its kernel
for the CPU at load time (``OPENBLAS_CORETYPE``): a Sandybridge kernel sums without fused
multiply-adds, a SkylakeX one with them, so a 6x6 product differs in its last bit. That is
harmless for a result read to a few digits, but an optimiser amplifies it: the best motion's
SLSQP (`sfcore.planning.best_motion`) ended 2 % apart in its predicted r95 on the SR-402DD from
one bit of difference (docs/which-motion.md). These functions sum each entry left to right in
plain IEEE arithmetic (``einsum`` without its BLAS path, or loops compiled without fast-math),
the same on every x86-64 machine. They are for the small matrices of a model (at most a few
dozen rows); big ones belong to BLAS.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
from numpy.typing import ArrayLike

from .lanes import LANES, add, packed, scale, splat


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for matrices ``(..., i, j) @ (..., j, k)`` (leading dimensions broadcast), each
    entry summed over ``j`` in order: ``einsum``'s own loop, never BLAS (``optimize=False``).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.ndim == 1 and b.ndim == 1:
        return np.einsum("j,j->", a, b, optimize=False)
    if b.ndim == 1:
        return np.einsum("...ij,...j->...i", a, b, optimize=False)
    if a.ndim == 1:
        return np.einsum("j,...jk->...k", a, b, optimize=False)
    return np.einsum("...ij,...jk->...ik", a, b, optimize=False)


def libm(function: Callable[..., float], *arrays: ArrayLike) -> np.ndarray:
    """``function`` (one of `math`'s: ``math.cos``, ``math.atan2``, ``math.log``...) elementwise
    over the broadcast ``arrays``, by the C library's scalar code. numpy's own ``np.cos`` and its
    kin are libm's on most CPUs but SVML's on AVX-512, a last bit apart, which an optimiser
    amplifies. For the few values a model is built from, not for big arrays.
    """
    if len(arrays) == 1:  # the common case, without numpy's broadcasting (most of the cost for a few angles)
        one = np.asarray(arrays[0], dtype=float)
        return np.array([function(value) for value in one.ravel().tolist()], dtype=float).reshape(one.shape)
    parts = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in arrays))
    flat = [function(*values) for values in zip(*(part.ravel().tolist() for part in parts))]
    return np.array(flat, dtype=float).reshape(parts[0].shape)


def power(x: ArrayLike, exponent: float) -> np.ndarray:
    """``x ** exponent`` elementwise by the C library's ``pow``. numpy's ``**`` (beyond the
    exponents it special-cases: -1, 0, 0.5, 1, 2) is SVML's code on AVX-512, and that code's
    last bit differs between Intel's and AMD's CPUs: on an AMD EPYC (Zen 4) 6-17 of a minimum-jerk
    line's 170 samples of ``tau**3``, ``tau**4``, ``tau**5``, which moved the best motion's plan.
    libm's ``pow`` is numpy's own at its baseline, so the plans are those of every other CPU.
    A Python loop (2 ms for a 2 s line's 4000 samples, 1.5 % of the UR5's best-timed line search):
    numba would call the same ``pow``, but where Intel's SVML is installed it vectorises the loop
    with SVML's.
    """
    return libm(math.pow, x, float(exponent))


def norm(x: np.ndarray) -> float:
    """The Euclidean norm of a vector ``(k,)``, by ``math.hypot`` (``np.linalg.norm`` calls BLAS)."""
    return math.hypot(*(float(v) for v in np.ravel(x)))


@numba.njit(cache=True, inline="always", error_model="numpy", boundscheck=False)
def _columns(b: np.ndarray, j: int, first: int):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
    """``b[j, first:first + 8]`` as a lane tuple (`sfcore.lanes`)."""
    return (b[j, first], b[j, first + 1], b[j, first + 2], b[j, first + 3], b[j, first + 4], b[j, first + 5],
            b[j, first + 6], b[j, first + 7])


@numba.njit(cache=True, inline="always", error_model="numpy", boundscheck=False)
def _put_columns(out: np.ndarray, i: int, first: int, x) -> None:  # type: ignore[no-untyped-def]  # pragma: no cover
    """``out[i, first:first + 8] = x`` for a lane tuple ``x``."""
    out[i, first], out[i, first + 1], out[i, first + 2], out[i, first + 3] = x[0], x[1], x[2], x[3]
    out[i, first + 4], out[i, first + 5], out[i, first + 6], out[i, first + 7] = x[4], x[5], x[6], x[7]


@packed
@numba.njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def product_into(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out[:] = a @ b`` for 2-D ``a (i, j)``, ``b (j, k)``, ``out (i, k)`` (not overlapping
    ``a`` or ``b``), inside compiled code (numba's ``@`` calls BLAS): each entry summed over
    ``j`` in order, from 0. Eight columns of two rows at a time are lane tuples (`sfcore.lanes`:
    each lane's sum is its own, in the same order, so packed code gives the same bits), 2.5 times
    the plain loop's speed for a 12 x 24 by 24 x 24 product (the covariance step's); the columns
    past the last eight and an odd last row in plain loops.
    """
    rows, inner, cols = a.shape[0], a.shape[1], b.shape[1]
    blocks = cols // LANES
    for i in range(0, rows - 1, 2):
        for block in range(blocks):
            first = block * LANES
            upper, lower = splat(0.0), splat(0.0)
            for j in range(inner):
                column = _columns(b, j, first)
                upper = add(upper, scale(a[i, j], column))
                lower = add(lower, scale(a[i + 1, j], column))
            _put_columns(out, i, first, upper)
            _put_columns(out, i + 1, first, lower)
    if rows % 2:
        for block in range(blocks):
            first = block * LANES
            upper = splat(0.0)
            for j in range(inner):
                upper = add(upper, scale(a[rows - 1, j], _columns(b, j, first)))
            _put_columns(out, rows - 1, first, upper)
    for i in range(rows):
        for k in range(blocks * LANES, cols):
            total = 0.0
            for j in range(inner):
                total += a[i, j] * b[j, k]
            out[i, k] = total


@packed
@numba.njit(cache=True, nogil=True)
def product(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``a @ b`` for 2-D ``a (i, j)``, ``b (j, k)`` inside compiled code (`product_into`)."""
    out = np.empty((a.shape[0], b.shape[1]))
    product_into(a, b, out)
    return out


@numba.njit(cache=True, nogil=True)
def product_transposed(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``a @ b.T`` for 2-D ``a (i, j)``, ``b (k, j)``, inside compiled code: each entry summed over
    ``j`` in order.
    """
    rows, inner, cols = a.shape[0], a.shape[1], b.shape[0]
    out = np.zeros((rows, cols))
    for i in range(rows):
        for k in range(cols):
            total = 0.0
            for j in range(inner):
                total += a[i, j] * b[k, j]
            out[i, k] = total
    return out


@numba.njit(cache=True, nogil=True)
def _inverse(a: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Gauss-Jordan elimination with partial pivoting (the first largest pivot) of one square matrix."""
    n = a.shape[0]
    work = a.copy()
    out = np.eye(n)
    for col in range(n):
        pivot = col
        for row in range(col + 1, n):
            if abs(work[row, col]) > abs(work[pivot, col]):
                pivot = row
        if work[pivot, col] == 0.0:
            raise ValueError("singular matrix")
        if pivot != col:
            for k in range(n):
                work[col, k], work[pivot, k] = work[pivot, k], work[col, k]
                out[col, k], out[pivot, k] = out[pivot, k], out[col, k]
        scale = 1.0 / work[col, col]
        for k in range(n):
            work[col, k] *= scale
            out[col, k] *= scale
        for row in range(n):
            factor = work[row, col]
            if row != col and factor != 0.0:
                for k in range(n):
                    work[row, k] -= factor * work[col, k]
                    out[row, k] -= factor * out[col, k]
    return out


@numba.njit(cache=True, nogil=True)
def _inverse_batch(a: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    out = np.empty_like(a)
    for i in range(a.shape[0]):
        out[i] = _inverse(a[i])
    return out


def inverse(a: np.ndarray) -> np.ndarray:
    """The inverse of square matrices ``(..., n, n)`` by Gauss-Jordan elimination with partial
    pivoting, in a fixed order; raises ``numpy.linalg.LinAlgError`` for an exactly singular one.
    """
    a = np.ascontiguousarray(a, dtype=float)
    if a.ndim < 2 or a.shape[-1] != a.shape[-2]:
        raise ValueError(f"inverse() takes square matrices (..., n, n), got shape {a.shape}")
    flat = a.reshape(-1, a.shape[-1], a.shape[-1])
    try:
        return _inverse_batch(flat).reshape(a.shape)
    except ValueError as err:
        raise np.linalg.LinAlgError(str(err)) from None


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a^-1 b`` for a square ``a (n, n)`` and ``b (n,)`` or ``(n, k)``, in a fixed order
    (`inverse`, then `matmul`; for the small, well-conditioned systems of a model).
    """
    return matmul(inverse(a), b)


@numba.njit(cache=True, nogil=True, inline="always")
def cholesky_into(a: np.ndarray, low: np.ndarray, tolerance: float) -> bool:  # pragma: no cover - compiled
    """The lower Cholesky factor of the symmetric ``a`` (k, k) into ``low`` (zeros above), row by
    row; False, with ``low`` partly written, where a pivot is not above ``tolerance`` times its
    diagonal entry (``a`` not positive definite enough).
    """
    k = a.shape[0]
    for i in range(k):
        for j in range(i + 1):
            s_ = a[i, j]
            for m in range(j):
                s_ -= low[i, m] * low[j, m]
            if i == j:
                if not s_ > tolerance * (a[i, i] + 1e-300):
                    return False
                low[i, i] = np.sqrt(s_)
            else:
                low[i, j] = s_ / low[j, j]
    return True


@numba.njit(cache=True, nogil=True, inline="always")
def cholesky_solve_into(low: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out = (L L^T)^-1 rhs`` for the factor ``low`` of `cholesky_into`: ``L y = rhs``, then
    ``L^T out = y``, in place in ``out`` (k,).
    """
    k = low.shape[0]
    for i in range(k):
        s_ = rhs[i]
        for m in range(i):
            s_ -= low[i, m] * out[m]
        out[i] = s_ / low[i, i]
    for i in range(k - 1, -1, -1):
        s_ = out[i]
        for m in range(i + 1, k):
            s_ -= low[m, i] * out[m]
        out[i] = s_ / low[i, i]


@numba.njit(cache=True, nogil=True)
def psd_root(cov: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """A lower-triangular ``L`` with ``L Lᵀ = cov`` for a positive semi-definite ``cov``: Cholesky
    in a fixed order, a pivot at or below ``1e-14`` of the largest diagonal giving a zero column
    (the delayed states of a loop nearly repeat each other; at the start nothing is uncertain).
    """
    size = cov.shape[0]
    low = np.zeros((size, size))
    scale = 0.0
    for i in range(size):
        scale = max(scale, cov[i, i])
    tolerance = 1e-14 * scale
    for j in range(size):
        pivot = cov[j, j]
        for c in range(j):
            pivot -= low[j, c] * low[j, c]
        if pivot <= tolerance:
            continue
        low[j, j] = np.sqrt(pivot)
        for i in range(j + 1, size):
            total = cov[i, j]
            for c in range(j):
                total -= low[i, c] * low[j, c]
            low[i, j] = total / low[j, j]
    return low


@numba.njit(cache=True, nogil=True)
def symmetric_eigen(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Eigenvalues (ascending) and unit eigenvectors (columns) of a small symmetric matrix, by
    cyclic Jacobi rotations in a fixed order: the same bits under every BLAS kernel (LAPACK's
    ``eigh`` is not), and for the 3 x 3 and 6 x 6 matrices of the planners' inner loops a fraction
    of the cost of a call into LAPACK. Only the lower triangle of ``a`` is read.

    Sweeps over the pairs ``(p, q)``, ``p < q``, in row order, each rotation zeroing ``a[p, q]``
    (Golub and Van Loan, algorithm 8.5.3, with Rutishauser's stable angle), until the off-diagonal
    part is below ``1e-15`` of the diagonal's scale or 50 sweeps. Ties in the sorting keep the
    lower index first.

    Returns:
        ``(w, V)``: shape ``(n,)`` and ``(n, n)``, ``a V = V diag(w)``.
    """
    n = a.shape[0]
    m = np.empty((n, n))
    for i in range(n):
        for j in range(i + 1):
            m[i, j] = m[j, i] = a[i, j]
    vec = np.eye(n)
    for _ in range(50):
        off, scale = 0.0, 0.0
        for i in range(n):
            scale += m[i, i] * m[i, i]
            for j in range(i):
                off += m[i, j] * m[i, j]
        if off <= 1e-30 * scale or off == 0.0:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                if m[p, q] == 0.0:
                    continue
                theta = (m[q, q] - m[p, p]) / (2.0 * m[p, q])
                t = (1.0 if theta >= 0.0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):  # columns p and q, then rows p and q
                    mkp, mkq = m[k, p], m[k, q]
                    m[k, p] = c * mkp - s * mkq
                    m[k, q] = s * mkp + c * mkq
                for k in range(n):
                    mpk, mqk = m[p, k], m[q, k]
                    m[p, k] = c * mpk - s * mqk
                    m[q, k] = s * mpk + c * mqk
                m[p, q] = m[q, p] = 0.0
                for k in range(n):
                    vkp, vkq = vec[k, p], vec[k, q]
                    vec[k, p] = c * vkp - s * vkq
                    vec[k, q] = s * vkp + c * vkq
    w = np.empty(n)
    for i in range(n):
        w[i] = m[i, i]
    order = np.argsort(w, kind="mergesort")  # stable: a tie keeps the lower index first
    out = np.empty((n, n))
    for j in range(n):
        for i in range(n):
            out[i, j] = vec[i, order[j]]
    return w[order], out
