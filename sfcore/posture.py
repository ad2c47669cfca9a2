"""A home posture that a task can start from: inside the joint limits and away from singularities.

The neutral posture of a URDF (zeros, or the middle of a joint's range when zero is outside it) is
often singular: a planar arm or a finger stretched out, a 6-DOF arm straight up. There the
Jacobian loses rank, inverse kinematics stalls and eq. (7)'s N has a zero singular value, so no
task can start. The rule here: keep the neutral posture when its Jacobian is well conditioned
(the smallest of its ``rank`` singular values at least `WELL_CONDITIONED` of the largest);
otherwise move it, within the limits, to the nearest local maximum of Yoshikawa's manipulability
(the product of those singular values), a weak pull keeping it near the neutral posture and a log
barrier keeping it away from the limits.
Users who want another home give ``q_home`` (the API) or ``robot.q_init`` (configs).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.optimize import minimize

from .fixed_order import libm

#: The smallest-to-largest singular value ratio from which a neutral posture is kept as it is.
WELL_CONDITIONED = 0.2
#: Distance kept from a finite joint limit, as a share of the joint's range.
LIMIT_MARGIN = 0.05
#: How strongly the home is pulled to the neutral posture, per rad^2 (or m^2), against log manipulability.
PULL = 1e-2
#: Weight of the log barrier that keeps the home away from finite joint limits.
BARRIER = 0.5


def neutral_posture(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Zeros, or the middle of a joint's range where zero is outside it; shape ``(n,)``."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    outside = np.isfinite(lower) & np.isfinite(upper) & ((lower > 0) | (upper < 0))
    middle = 0.5 * (np.where(outside, lower, 0.0) + np.where(outside, upper, 0.0))
    return np.where(outside, middle, 0.0)


def singular_values(jacobian: np.ndarray, rank: int) -> np.ndarray:
    """The ``rank`` largest singular values of a Jacobian, shape ``(rank,)``, largest first."""
    return np.linalg.svd(np.asarray(jacobian, dtype=float), compute_uv=False)[:rank]


def generic_rank(jacobian: Callable[[np.ndarray], np.ndarray], lower: np.ndarray, upper: np.ndarray,
                 samples: int = 8, seed: int = 0) -> int:
    """The rank of the Jacobian at generic postures (the most over a few drawn within the limits):
    a planar arm asked for three axes has rank 2 everywhere, and that is not a singularity.
    """
    rng = np.random.default_rng(seed)
    lo, hi = _box(lower, upper, neutral_posture(lower, upper))
    ranks = [np.linalg.matrix_rank(jacobian(rng.uniform(lo, hi)), tol=1e-9) for _ in range(samples)]
    return max(1, int(max(ranks)))


def conditioning(jac: np.ndarray, rank: int) -> float:
    """Smallest over largest of the ``rank`` top singular values: 1 round, 0 singular."""
    sigma = singular_values(jac, rank)
    return float(sigma[-1] / sigma[0]) if sigma[0] > 0 else 0.0


def well_conditioned_posture(jacobian: Callable[[np.ndarray], np.ndarray], lower: np.ndarray,
                             upper: np.ndarray, *, neutral: np.ndarray | None = None,
                             threshold: float = WELL_CONDITIONED) -> np.ndarray:
    """A home posture inside the limits whose Jacobian is well conditioned; shape ``(n,)``.

    Args:
        jacobian: The tip Jacobian at a posture, ``q (n,) -> (m, n)`` [m/rad].
        lower: Lower joint limits, shape ``(n,)`` [rad or m]; -inf where none.
        upper: Upper joint limits, shape ``(n,)``; +inf where none.
        neutral: Where to start; default `neutral_posture`.
        threshold: The conditioning (`conditioning`) from which the start is kept as it is.

    Returns:
        ``neutral`` if well conditioned, else the best local maximum of log manipulability minus
        `PULL` times the squared distance to ``neutral`` plus `BARRIER` times the log of each
        joint's room to its limits, from ``neutral`` and a few fixed
        perturbations of it (deterministic: the same arm always gets the same home).
    """
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    start = neutral_posture(lower, upper) if neutral is None else np.asarray(neutral, dtype=float)
    rank = generic_rank(jacobian, lower, upper)
    if conditioning(jacobian(start), rank) >= threshold:
        return start
    lo, hi = _box(lower, upper, start)

    finite = np.isfinite(lower) & np.isfinite(upper)
    half = 0.5 * (upper[finite] - lower[finite])

    def cost(q: np.ndarray) -> float:
        sigma = singular_values(jacobian(q), rank)
        room = (q[finite] - lower[finite]) * (upper[finite] - q[finite]) / half**2  # 1 mid-range, 0 at a limit
        return float(-np.sum(libm(math.log, sigma + 1e-12)) + PULL * np.sum((q - start) ** 2)
                     - BARRIER * np.sum(libm(math.log, np.maximum(room, 1e-12))))  # libm's log: SVML's on AVX-512

    # A singular neutral posture is often a stationary point of the cost (a stretched planar arm
    # sits where moving the elbow either way helps equally), so the search also starts off it:
    # each joint bent either way, and a few fixed random bends of all of them.
    rng = np.random.default_rng(0)
    bends = [sign * 0.6 * np.eye(start.size)[i] for i in range(start.size) for sign in (-1.0, 1.0)]
    bends += [rng.choice((-0.6, 0.6), size=start.size) for _ in range(6)]
    starts = [start] + [np.clip(start + bend, lo, hi) for bend in bends]
    found = [minimize(cost, q, method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)),
                      options={"maxiter": 200}) for q in starts]
    # Only the searches that end near the least cost can tie; one of each cluster is polished.
    least = min(r.fun for r in found)
    near: list[np.ndarray] = []
    for r in sorted(found, key=lambda r: r.fun):
        if r.fun <= least + 1e-4 * max(1.0, abs(least)) and all(np.max(np.abs(r.x - q)) > 1e-3 for q in near):
            near.append(r.x)
    return choose_optimum([_polish(cost, q, lo, hi) for q in near], cost)


def choose_optimum(candidates: list[np.ndarray], cost: Callable[[np.ndarray], float], *,
                   cost_tolerance: float = 1e-7, posture_tolerance: float = 1e-6) -> np.ndarray:
    """The best of several local optima, by a rule that rounding cannot flip; shape ``(n,)``.

    Mirror optima (an elbow bent up or down) have equal costs in exact arithmetic, and which one
    a search reaches first, or which one looks better in the last bit, depends on the BLAS kernel.
    So all candidates within ``cost_tolerance`` (relative, at least absolute) of the least cost tie,
    and of those the lexicographically smallest posture wins, comparing joint by joint and calling
    two angles equal within ``posture_tolerance`` [rad or m].

    Args:
        candidates: Local optima, each of shape ``(n,)``, polished to well within ``posture_tolerance``.
        cost: The cost they minimise.
        cost_tolerance: Relative cost difference under which two optima tie.
        posture_tolerance: Joint difference under which two optima agree in that joint.
    """
    costs = np.array([cost(q) for q in candidates])
    least = float(np.min(costs))
    tied = [q for q, c in zip(candidates, costs, strict=True) if c <= least + cost_tolerance * max(1.0, abs(least))]
    best = tied[0]
    for q in tied[1:]:
        for a, b in zip(q, best, strict=True):
            if abs(a - b) > posture_tolerance:
                if a < b:
                    best = q
                break
    return best


def _polish(cost: Callable[[np.ndarray], float], q: np.ndarray, lo: np.ndarray, hi: np.ndarray,
            step: float = 1e-4, iterations: int = 20) -> np.ndarray:
    """Newton's method on central differences, from a search's end to the optimum itself.

    A quasi-Newton search stops at its tolerance, somewhere within about 1e-5 rad of the optimum
    that depends on rounding; this polish moves on to where the central-difference gradient
    vanishes, which rounding moves by only about ``eps |cost| / step`` over the cost's curvature
    (1e-10 rad here). Joints at a bound of the box stay there.
    """
    q = np.clip(np.asarray(q, dtype=float), lo, hi)
    n = q.size
    eye = np.eye(n)

    def gradient(x: np.ndarray) -> np.ndarray:
        return np.array([(cost(x + step * e) - cost(x - step * e)) / (2 * step) for e in eye])

    free = (q > lo + step) & (q < hi - step)
    if not free.any():
        return q
    # The Hessian once, at the search's end (a chord method: the search left q close enough that
    # it converges in a few steps, and its fixed point does not depend on the Hessian).
    hessian = np.array([(gradient(q + step * e) - gradient(q - step * e)) / (2 * step) for e in eye])
    hessian = 0.5 * (hessian + hessian.T)[np.ix_(free, free)]
    if np.any(np.linalg.eigvalsh(hessian) <= 0.0):  # not a minimum: leave it as the search left it
        return q
    for _ in range(iterations):
        delta = np.zeros(n)
        delta[free] = -np.linalg.solve(hessian, gradient(q)[free])
        moved = np.clip(q + delta, lo, hi)
        if not cost(moved) <= cost(q) + 1e-12 * max(1.0, abs(cost(q))):
            break
        q, shift = moved, float(np.max(np.abs(moved - q)))
        if shift < 1e-13:
            break
    return q


def _box(lower: np.ndarray, upper: np.ndarray, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The limits shrunk by `LIMIT_MARGIN` of their range; a joint without limits gets +-pi about ``centre``."""
    finite = np.isfinite(lower) & np.isfinite(upper)
    margin = np.where(finite, LIMIT_MARGIN * (upper - lower), 0.0)
    lo = np.where(finite, lower + margin, centre - np.pi)
    hi = np.where(finite, upper - margin, centre + np.pi)
    return lo, hi
