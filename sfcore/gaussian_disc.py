"""The hit of a Gaussian offset across the path: the probability that it falls within a disc
about the ball, and the disc's radius for a given probability (r95). One axis for a planar arm
(closed form), two for a 3-D one (quadrature over the minor axis): smooth in the covariance, so
that an optimiser can difference them (`sfcore.planning.best_motion`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ndtr, ndtri  # the normal CDF and its inverse; scipy.stats would add 0.4 s to every import

from .exceptions import InvalidInputError

_LEGENDRE = np.polynomial.legendre.leggauss(64)


def _finite_covariance(covariance: ArrayLike) -> np.ndarray:
    cov = np.atleast_2d(np.asarray(covariance, dtype=float))
    if not np.all(np.isfinite(cov)):
        raise InvalidInputError("the covariance across the path has non-finite entries: the linear prediction "
                                "diverged (an unstable open loop over a long motion)")
    return cov


def across_path_basis(tangent: ArrayLike) -> np.ndarray:
    """An orthonormal basis of the plane (or line) across the path, shape ``(m, m - 1)``, for a
    tangent ``(m,)`` (any length but 0): the columns of the Householder reflection that maps the
    tangent onto its largest axis, that axis left out. Closed form, so that its last bit does not
    move with the BLAS kernel (an SVD's does); the disc's radius does not depend on the choice.
    """
    t = np.asarray(tangent, dtype=float)
    t = t / float(np.sqrt(np.sum(t * t)))
    k = int(np.argmax(np.abs(t)))  # the first largest: a rule for ties
    v = t.copy()
    v[k] += 1.0 if t[k] >= 0.0 else -1.0
    reflection = np.eye(t.size) - (2.0 / float(np.sum(v * v))) * v[:, None] * v[None, :]
    return np.delete(reflection, k, axis=1)


def _axes(cov: np.ndarray) -> tuple[float, float]:
    """The eigenvalues of a symmetric 2x2 covariance, larger first and clipped at 0, in closed
    form (LAPACK's would move with the BLAS kernel in the last bit, which an optimiser amplifies).
    """
    mean, half = 0.5 * (cov[0, 0] + cov[1, 1]), 0.5 * (cov[0, 0] - cov[1, 1])
    spread = float(np.hypot(half, 0.5 * (cov[0, 1] + cov[1, 0])))
    return max(mean + spread, 0.0), max(mean - spread, 0.0)


def gaussian_hit_probability(covariance: ArrayLike, radius: float) -> float:
    """The probability that a zero-mean Gaussian offset across the path, covariance shape
    ``(k, k)`` with ``k`` = 1 (planar arm) or 2 [m^2], is shorter than ``radius`` [m]: closed
    form for one axis; for two, ``E_z[2Φ(sqrt((r² - λ₂ z²) / λ₁)) - 1]`` over the minor axis' ``z``
    by 64-point Gauss-Legendre quadrature (smooth in the covariance, so that an optimiser can
    difference it).
    """
    cov = _finite_covariance(covariance)
    if cov.shape[0] == 1:
        sigma = np.sqrt(max(cov[0, 0], 0.0))
        return 1.0 if sigma == 0.0 else float(2 * ndtr(radius / sigma) - 1)
    major, minor = _axes(cov)
    if major <= 0.0:
        return 1.0
    minor = max(minor, 1e-18 * major)
    nodes, weights = _LEGENDRE
    half = min(radius / np.sqrt(minor), 8.0)
    z = half * nodes
    core = np.sqrt(np.maximum(radius * radius - minor * z * z, 0.0) / major)
    # math.exp, not numpy's: numpy's exp is its own SIMD code on AVX-512 and libm's elsewhere, a
    # last bit apart, and the best motion's optimiser, fed this, found another optimum (r95 1.95
    # against 3.78 mm on the Panda's physical task from a one-ulp change in these exponentials)
    density = np.array([math.exp(-x * x / 2) for x in z.tolist()])
    return float(half * np.sum(weights * density * (2 * ndtr(core) - 1)) / np.sqrt(2 * np.pi))


def gaussian_radius(covariance: ArrayLike, share: float = 0.95) -> float:
    """The radius of the disc about 0 that holds ``share`` of a zero-mean Gaussian offset across
    the path [m] (`gaussian_hit_probability`, solved for the radius by Brent's method; closed
    form for one axis): the predicted r95 for ``share=0.95``.
    """
    from scipy.optimize import brentq

    cov = _finite_covariance(covariance)
    if cov.shape[0] == 1:
        return float(np.sqrt(max(cov[0, 0], 0.0)) * ndtri(0.5 + share / 2))
    major, minor = _axes(cov)
    if major <= 0.0:
        return 0.0
    top = 5.0 * np.sqrt(major + max(minor, 1e-18 * major))  # P(top) > 0.96 (Chebyshev: 1 - 1/25)
    return float(brentq(lambda r: gaussian_hit_probability(cov, r) - share, 0.0, top, xtol=1e-12 * top, rtol=1e-12))
