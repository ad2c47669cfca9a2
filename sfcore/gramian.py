"""The output controllability Gramian of eq. (3)-(5): where torque noise moves the end point
within a horizon ``T``, by Van Loan's block exponential (the reference) and in closed modal form
(what the planner uses), and its principal direction.
"""

from __future__ import annotations

import functools

import numba
import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import expm

from .exceptions import InvalidInputError
from .fixed_order import cholesky_into, product, product_transposed, symmetric_eigen
from .linearization import LinearModel, PostureTerms, posture_terms
from .model import Arm
from .sign_convention import positive_first


def output_gramian(lin: LinearModel, horizon: float) -> np.ndarray:
    r"""Finite-horizon output controllability Gramian of eq. (3)-(5), by Van Loan's method.

    $$W(T) = \int_0^T C e^{As} B B^T e^{A^T s} C^T \, ds$$

    computed with one block matrix exponential (the reference for `gramian`, which is
    what the planner uses). For a horizontal arm (``G = 0``) it is
    ``(T^3 / 3) J M^-1 M^-T J^T``, whose principal direction is ``u_N1``; under gravity it weighs
    the powers of ``M^-1 G`` by what they do within ``T`` rather than by their size alone.

    Args:
        lin: The linear model.
        horizon: ``T`` [s].

    Returns:
        Shape ``(m, m)`` [m^2 / (N^2 m^2 s)].
    """
    _check_horizon(horizon)
    a_mat, b_mat, c_mat = lin
    size = a_mat.shape[0]
    block = np.zeros((2 * size, 2 * size))
    block[:size, :size] = -a_mat
    block[:size, size:] = b_mat @ b_mat.T
    block[size:, size:] = a_mat.T
    exp = expm(block * horizon)
    state = exp[size:, size:].T @ exp[:size, size:]
    state = 0.5 * (state + state.T)
    return c_mat @ state @ c_mat.T


def _check_horizon(horizon: float) -> None:
    if not (isinstance(horizon, (int, float, np.floating)) and np.isfinite(horizon) and horizon > 0):
        raise InvalidInputError(f"the Gramian horizon should be a finite number > 0 s, got {horizon!r}")


@numba.njit(cache=True, nogil=True)
def _gramian_modal(mass: np.ndarray, gravity_jacobian: np.ndarray, jac: np.ndarray, horizon: float,
                   x: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, float]:  # pragma: no cover
    """`gramian` with the Gauss-Legendre rule ``(x, w)`` on [-1, 1]; also returns
    ``max √|λ| T``, from which the caller checks that the rule had enough nodes.
    """
    inv_l = _inverse_cholesky_factor(mass)
    h_mat = -product_transposed(product(inv_l, gravity_jacobian), inv_l)
    lam, u = symmetric_eigen(0.5 * (h_mat + h_mat.T))
    r_mat = product(inv_l.T.copy(), u)
    n, nodes = lam.shape[0], x.shape[0]
    sigma = np.empty((nodes, n))
    for k in range(nodes):
        s = 0.5 * horizon * (x[k] + 1.0)
        for a in range(n):
            x2 = lam[a] * s * s
            if abs(x2) < 1e-6:
                sigma[k, a] = s * (1.0 + x2 / 6.0 + x2 * x2 / 120.0)
            elif x2 > 0:
                root = np.sqrt(x2)
                sigma[k, a] = s * np.sinh(root) / root
            else:
                root = np.sqrt(-x2)
                sigma[k, a] = s * np.sin(root) / root
    gamma = np.zeros((n, n))
    for k in range(nodes):
        weight = 0.5 * horizon * w[k]
        for a in range(n):
            for b in range(n):
                gamma[a, b] += weight * sigma[k, a] * sigma[k, b]
    jr = product(jac, r_mat)
    core = product(r_mat.T.copy(), r_mat) * gamma
    out = product_transposed(product(jr, core), jr)
    return 0.5 * (out + out.T), np.sqrt(np.max(np.abs(lam))) * horizon


@numba.njit(cache=True, nogil=True)
def _inverse_cholesky_factor(mass: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``L^-1`` for ``M = L L^T`` (``M`` positive definite), in a fixed order: a Cholesky factor,
    then forward substitution column by column (LAPACK's bits follow the BLAS kernel).
    """
    n = mass.shape[0]
    low = np.zeros((n, n))
    if not cholesky_into(mass, low, 0.0):
        raise ValueError("the mass matrix is not positive definite")
    inv = np.zeros((n, n))
    for c in range(n):
        for i in range(c, n):
            total = 1.0 if i == c else 0.0
            for k in range(c, i):
                total -= low[i, k] * inv[k, c]
            inv[i, c] = total / low[i, i]
    return inv


@functools.lru_cache(maxsize=64)
def _gauss_legendre(nodes: int) -> tuple[np.ndarray, np.ndarray]:
    return np.polynomial.legendre.leggauss(nodes)


def _nodes_for(scale: float) -> int:
    """Gauss-Legendre nodes for modes up to ``√|λ| T = scale`` (rounded up to a multiple of 8)."""
    return int(8 * np.ceil((16 + 8 * scale) / 8))


def gramian(terms: PostureTerms, horizon: float) -> np.ndarray:
    r"""The output Gramian `output_gramian` in closed modal form, without an exponential.

    With ``M = L L^T`` and ``K = -M^{-1} G = L^{-T} H L^T``, ``H = -L^{-1} G L^{-T} = U Λ U^T``
    symmetric (``G`` is the Hessian of the potential energy), the impulse response of eq. (5) is
    ``C e^{As} B = J R Σ(s) R^T`` with ``R = L^{-T} U`` and
    ``Σ(s) = diag(sinh(√λ_a s) / √λ_a)`` (``sin`` for ``λ_a < 0``). Hence

    $$W(T) = (J R) \left[(R^T R) \circ \Gamma\right] (J R)^T, \qquad \Gamma_{ab} = \int_0^T σ_a(s) σ_b(s)\, ds,$$

    and ``Γ`` is integrated by Gauss-Legendre quadrature, exact to rounding for these entire
    functions with ``16 + 8 max √|λ| T`` nodes: Van Loan's to 1e-10 (tested), at a tenth of the cost.

    Args:
        terms: The posture terms (`sfcore.linearization.posture_terms`).
        horizon: ``T`` [s].

    Returns:
        Shape ``(m, m)`` [m^2 / (N^2 m^2 s)].
    """
    _check_horizon(horizon)
    nodes = 24
    while True:
        x, w = _gauss_legendre(nodes)
        out, scale = _gramian_modal(terms.mass, terms.gravity_jacobian, terms.jacobian, float(horizon), x, w)
        if _nodes_for(scale) <= nodes:
            return out
        nodes = _nodes_for(scale)


def gramian_direction_from(terms: PostureTerms, horizon: float) -> np.ndarray:
    """Principal direction of `gramian`, shape ``(m,)``, largest entry positive."""
    u = np.ascontiguousarray(symmetric_eigen(gramian(terms, horizon))[1][:, -1])
    return positive_first(u)  # compiled: numpy's sign_fix cost a sixth of the Gramian planner's time


def gramian_direction(arm: Arm, q: ArrayLike, horizon: float = 0.1) -> np.ndarray:
    """Principal direction of the output Gramian over ``horizon`` [s] at posture ``q``, shape
    ``(m,)``, largest entry positive (`error_direction` with ``source="gramian"``).
    """
    return gramian_direction_from(posture_terms(arm, q), horizon)
