"""The miss of a pass: where each trial crosses the ball, to second order in its error.

`sfcore.gaussian_disc` takes the error across the path at the nominal's hit as the miss. That is
its first order: a trial displaced by ``e_a`` along the path passes the ball ``τ = -e_a / |v|``
earlier or later, and by then two things have moved it across the path, both of second order in
the error but not small when the spread along the path is large against the one across it:

- its own error has moved on: ``ė_⊥ τ`` (the error's rate across the path, times the delay);
- the path has bent away: ``½ a_⊥ τ²`` (the nominal's acceleration across the path). A pass that
  slows to a turn at the ball has ``|a| / |v|²`` large: a trial behind it never reaches the ball.

So the miss is ``m = e_⊥ + τ ė_⊥ + ½ τ² a_⊥`` with ``(e, ė)`` Gaussian. Given ``e_a`` it is a
Gaussian across the path with a mean and a covariance of its own, so its probability within a
disc is one-dimensional Gauss-Hermite quadrature over ``e_a`` of offset-disc probabilities
(`offset_disc_probability`), and r95 is that solved for the radius: smooth in every input, so
that an optimiser can difference it (`sfcore.planning.best_motion`). Without a spread along the
path, an error rate or a bend it is `sfcore.gaussian_disc.gaussian_radius`.

Measured on the which-motion plans of session 17 (feed-forward) and 18 (computed torque at 5 Hz),
against their 10^4 trials: the first order said 0.049 mm for the UR5's plan under computed torque,
which comes to the ball at 3 mm/s and turns there, 0.174 mm in the trials; the second order says
6.1 mm (a trial behind the turn does not pass, so it overstates, and an optimiser leaves such a
pass). The UR3's feed-forward plan: 80, 123 and 119 mm (first, second, trials). Where the spread
along the path is small against the path's bend both agree to 1 %. It still understates where
the noise during the crossing itself counts (the SO-101's with its start free, feed-forward: 3.2,
4.6 and 14 mm);
`sfcore.approach` steps each draw through the crossing instead, at a hundred times the cost.
And a pass that slows runs on only ``v² / 2|a_t|`` past the ball (``a_t`` its deceleration along
the path): a trial behind it by more than that never crosses, and misses by what it lacks at the
nominal's stop; the deceleration does not enter the second order, so this is a term of its own
(the UR5's plan under computed torque with its start free, session 18, stopped within 0.36 of its
spread along the path; `benchmarks/pass_order.py` prints that ratio).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import ArrayLike
from scipy.special import exp2  # scalar C: the same bits on every CPU (numpy's exp is not)

from . import special
from .exceptions import InvalidInputError
from .fixed_order import matmul
from .gaussian_disc import across_path_basis

#: Nodes of the quadrature along the path (probabilists' Gauss-Hermite) and across it (Legendre).
ALONG_NODES = 32
ACROSS_NODES = 32
_nodes, _weights = np.polynomial.hermite_e.hermegauss(ALONG_NODES)
_KEPT = _weights / _weights.sum() > 1e-10  # 22 of 32: the rest weigh nothing at r95 (beyond 6.1 sigma)
_HERMITE = (_nodes[_KEPT], _weights[_KEPT] / _weights[_KEPT].sum())
_HERMITE_WEIGHTS = _HERMITE[1]
_LEGENDRE = np.polynomial.legendre.leggauss(ACROSS_NODES)
_ALONG_LEGENDRE = np.polynomial.legendre.leggauss(ALONG_NODES)  # along the path either side of a stop
_LOG2E_HALF = float(0.5 / np.log(2.0))  # exp(-x²/2) = 2^(-x² · log2(e) / 2)
_ROOT_TWO_PI = float(np.sqrt(2.0 * np.pi))


def offset_disc_probability(mean: np.ndarray, covariance: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """The probability that a Gaussian offset across the path is shorter than ``radius`` [m]
    (a number, or one per row ``(N,)``), for a batch: ``mean`` shape ``(N, k)``, ``covariance``
    ``(N, k, k)`` with ``k`` = 1 (planar arm) or 2 [m, m^2]; shape ``(N,)``. One axis in closed
    form; for two, Gauss-Legendre over the minor axis where its density is (within 8 standard
    deviations, inside the disc), the axes in closed form (no LAPACK, whose last bit moves with
    the BLAS kernel).
    """
    return OffsetDiscs(mean, covariance).probability(radius)


class OffsetDiscs:
    """A batch of Gaussian offsets across the path (`offset_disc_probability`), their axes found
    once, so that the probability within many radii (Brent's steps in `Pass.radius`) costs only
    the quadrature.
    """

    def __init__(self, mean: np.ndarray, covariance: np.ndarray):
        mean, cov = np.asarray(mean, dtype=float), np.asarray(covariance, dtype=float)
        self.rows, self.axes = mean.shape[0], mean.shape[1]
        if self.axes == 1:
            self._mean = np.ascontiguousarray(mean[:, 0])
            self._sigma = np.sqrt(np.maximum(cov[:, 0, 0], 1e-300))
            return
        a, b, c = cov[:, 0, 0], 0.5 * (cov[:, 0, 1] + cov[:, 1, 0]), cov[:, 1, 1]
        spread = np.sqrt(0.25 * (a - c) ** 2 + b * b)
        major = np.maximum(0.5 * (a + c) + spread, 1e-300)
        minor = np.maximum(0.5 * (a + c) - spread, 1e-18 * major)
        # the major axis' direction: (b, λ₁ - a) or (λ₁ - c, b), whichever is the longer (both are it)
        first = np.abs(major - a) >= np.abs(major - c)
        ux = np.where(first, b, major - c)
        uy = np.where(first, major - a, b)
        length = np.sqrt(ux * ux + uy * uy)
        round_ = length == 0.0  # a round covariance: any axes
        safe = np.where(round_, 1.0, length)
        ux, uy = np.where(round_, 1.0, ux / safe), np.where(round_, 0.0, uy / safe)
        self._along_major = mean[:, 0] * ux + mean[:, 1] * uy
        self._along_minor = -mean[:, 0] * uy + mean[:, 1] * ux
        self._s1, self._s2 = np.sqrt(major), np.sqrt(minor)

    def probability(self, radius: float | np.ndarray) -> np.ndarray:
        """The probability of each offset within ``radius`` [m] (a number or ``(N,)``), shape ``(N,)``."""
        radius = np.ascontiguousarray(np.broadcast_to(np.asarray(radius, dtype=float), (self.rows,)))
        out = np.empty(self.rows)
        if self.axes == 1:
            _one_axis_probabilities(self._mean, self._sigma, radius, out)
        else:
            _two_axis_probabilities(self._along_major, self._along_minor, self._s1, self._s2, radius, *_LEGENDRE, out)
        return out

    def weighted_probability(self, radius: float, weights: np.ndarray) -> float:
        """``np.sum(weights * self.probability(radius))``, to the bit (compiled up to `_numpy_sum`'s
        128 rows, numpy's own beyond).
        """
        out = self.probability(radius)
        return float(_weighted_sum(weights, out) if self.rows <= 128 else np.sum(weights * out))


# The quadrature compiled, numpy's arithmetic in numpy's order, so that the numbers (and the
# plans of `sfcore.planning.best_motion`, which differences them) are those of the numpy code it
# replaced (tests/test_passing.py keeps that code as its reference): 30 numpy operations on
# (22, 32) arrays took 0.1 ms a probability, 14.7 s of the 68 s the Kinova's plan with its start
# free took on one process (cProfile, session 26).


@numba.njit(cache=True, nogil=True, inline="always")
def _maximum(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.maximum`` of two numbers: a NaN wins."""
    return a if a >= b or a != a else b


@numba.njit(cache=True, nogil=True, inline="always")
def _minimum(a: float, b: float) -> float:  # pragma: no cover - compiled
    """``np.minimum`` of two numbers: a NaN wins."""
    return a if a <= b or a != a else b


@numba.njit(cache=True, nogil=True, inline="always")
def _numpy_sum(terms: np.ndarray, n: int) -> float:  # pragma: no cover - compiled
    """``np.sum(terms[:n])`` for ``n <= 128``, in numpy's order: its identity 0 plus its pairwise
    sum, which for 8 or more terms keeps eight running sums of every eighth term, adds them as a
    tree, then the rest one by one.
    """
    if n < 8:
        total = 0.0
        for i in range(n):
            total += terms[i]
        return 0.0 + total
    r0, r1, r2, r3, r4, r5, r6, r7 = terms[0], terms[1], terms[2], terms[3], terms[4], terms[5], terms[6], terms[7]
    i = 8
    while i < n - n % 8:
        r0 += terms[i]
        r1 += terms[i + 1]
        r2 += terms[i + 2]
        r3 += terms[i + 3]
        r4 += terms[i + 4]
        r5 += terms[i + 5]
        r6 += terms[i + 6]
        r7 += terms[i + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += terms[i]
        i += 1
    return 0.0 + total


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _one_axis_probabilities(mean: np.ndarray, sigma: np.ndarray, radius: np.ndarray,
                            out: np.ndarray) -> None:  # pragma: no cover - compiled
    for i in range(out.size):
        out[i] = (special.ndtr((radius[i] - mean[i]) / sigma[i], 1)
                  - special.ndtr((-radius[i] - mean[i]) / sigma[i], 1))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _two_axis_probabilities(along_major: np.ndarray, along_minor: np.ndarray, s1: np.ndarray, s2: np.ndarray,
                            radius: np.ndarray, nodes: np.ndarray, weights: np.ndarray,
                            out: np.ndarray) -> None:  # pragma: no cover - compiled
    terms = np.empty(nodes.size)
    for i in range(out.size):
        r = radius[i]
        lo = _maximum(along_minor[i] - 8.0 * s2[i], -r)  # where the minor axis' density is, inside the disc
        hi = _minimum(along_minor[i] + 8.0 * s2[i], r)
        half = _maximum(0.5 * (hi - lo), 0.0)
        middle = 0.5 * (hi + lo)
        scale = _ROOT_TWO_PI * s2[i]
        for j in range(nodes.size):
            y = middle + half * nodes[j]
            chord = math.sqrt(_maximum(r * r - y * y, 0.0))
            z = (y - along_minor[i]) / s2[i]
            density = special.exp2(-_LOG2E_HALF * z * z, 1) / scale
            inside = (special.ndtr((chord - along_major[i]) / s1[i], 1)
                      - special.ndtr((-chord - along_major[i]) / s1[i], 1))
            terms[j] = weights[j] * density * inside
        out[i] = half * _numpy_sum(terms, nodes.size)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _weighted_sum(weights: np.ndarray, values: np.ndarray) -> float:  # pragma: no cover - compiled
    terms = np.empty(values.size)
    for i in range(values.size):
        terms[i] = weights[i] * values[i]
    return _numpy_sum(terms, values.size)


class Pass:
    """The miss of a pass to second order (the module's text), ready for `probability` and `radius`.

    Args:
        covariance: Covariance of the end point's error and its rate ``(e, ė)`` at the hit,
            shape ``(2m, 2m)`` [m^2, m^2/s, m^2/s^2].
        velocity: The nominal end point's velocity at the hit, shape ``(m,)`` [m/s] (not 0).
        acceleration: Its acceleration, shape ``(m,)`` [m/s^2].
    """

    def __init__(self, covariance: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike):
        w = np.asarray(covariance, dtype=float)
        v, a = np.asarray(velocity, dtype=float), np.asarray(acceleration, dtype=float)
        m = v.size
        if w.shape != (2 * m, 2 * m) or a.shape != (m,):
            raise InvalidInputError(f"a pass in {m} axes needs a ({2 * m}, {2 * m}) covariance and an acceleration "
                                    f"({m},), got {w.shape} and {a.shape}")
        if not np.all(np.isfinite(w)):
            raise InvalidInputError("the covariance of the error at the hit has non-finite entries: the linear "
                                    "prediction diverged (an unstable open loop over a long motion)")
        speed = float(np.sqrt(np.sum(v * v)))
        if not speed > 0.0:
            raise InvalidInputError("the nominal is at rest at the hit: no pass")
        basis = across_path_basis(v)
        frame = np.zeros((1 + 2 * (m - 1), 2 * m))  # (e_a, e_⊥, ė_⊥) of (e, ė)
        frame[0, :m] = v / speed
        frame[1:m, :m] = basis.T
        frame[m:, m:] = basis.T
        z = matmul(matmul(frame, w), frame.T)
        var_along = max(float(z[0, 0]), 0.0)
        cross = z[1:, 0]
        gain = cross / var_along if var_along > 0.0 else np.zeros_like(cross)
        rest = z[1:, 1:] - gain[:, None] * cross[None, :]  # (e_⊥, ė_⊥) given e_a
        self._spread = float(np.sqrt(var_along))
        self._gain, self._rest, self._speed = gain, rest, speed
        self._bend = np.array([float(np.sum(basis[:, i] * a)) for i in range(m - 1)])
        # a pass that slows runs on ``reach = v² / 2|a_t|`` past the ball: a trial further behind
        # stops short, by what it lacks at the nominal's stop (its delay clamped there)
        slowing = -float(np.sum(v * a)) / speed
        self._stop_time = speed / slowing if slowing > 0.0 else np.inf
        self._reach = 0.5 * speed * self._stop_time
        # where no trial the quadrature weighs is that far behind, the Gauss-Hermite nodes along the
        # path hold for every radius; past that the integrand has a kink there, and Gauss-Legendre
        # either side of it takes over (`probability`)
        self.stops = self._reach < _HERMITE[0].max() * self._spread
        with np.errstate(over="ignore", invalid="ignore"):
            self.mean, self.covariance, self.short = self._given_along(self._spread * _HERMITE[0])
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.covariance))):
            # a crawl against a huge spread: the delays overflow (a diverged open loop, the Kinova's)
            raise InvalidInputError("the pass's miss overflowed: the nominal crawls past the ball against a spread "
                                    f"along the path of {self._spread:.3g} m (the prediction diverged)")
        with np.errstate(over="ignore", invalid="ignore"):  # a diverged spread: refused by `radius`, not here
            self._at_nodes = None if self.stops else OffsetDiscs(self.mean, self.covariance)
            # past the stop's kink the nodes do not depend on the radius: their discs' axes and
            # the weighted density once, not at each of Brent's radii (the Kinova's passes stop)
            self._past_stop = self._legendre_piece(max(-8.0 * self._spread, -self._reach), 8.0 * self._spread) \
                if self.stops else None

    def _given_along(self, along: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The miss across the path given the error along it, ``along (N,)`` [m]: its mean ``(N, k)``,
        covariance ``(N, k, k)`` and the shortfall along the path at a stop ``(N,)``
        (``m = e_⊥ + τ ė_⊥ + ½ τ² a_⊥``, ``(e_⊥, ė_⊥) = gain e_a +`` a Gaussian of covariance `_rest`).
        """
        k = self._bend.size
        gain, rest = self._gain, self._rest
        short = np.maximum(-along - self._reach, 0.0) if self.stops else np.zeros_like(along)
        delay = np.minimum(-along / self._speed, self._stop_time)[:, None, None]
        mean = (gain[:k] + delay[:, :, 0] * gain[k:]) * along[:, None] + 0.5 * delay[:, :, 0] ** 2 * self._bend[None, :]
        cov = rest[:k, :k] + delay * (rest[:k, k:] + rest[k:, :k]) + delay * delay * rest[k:, k:]
        return mean, cov, short

    def _legendre_piece(self, low: float, high: float) -> tuple[float, np.ndarray, np.ndarray, OffsetDiscs] | None:
        """Gauss-Legendre along the path over ``[low, high]`` [m]: the half width, each node's
        weight times its density, its shortfall at the stop and its offset discs; None if empty.
        """
        if high <= low:
            return None
        nodes, weights = _ALONG_LEGENDRE
        half = 0.5 * (high - low)
        along = 0.5 * (high + low) + half * nodes
        mean, cov, short = self._given_along(along)
        density = exp2(-_LOG2E_HALF * (along / self._spread) ** 2) / (np.sqrt(2.0 * np.pi) * self._spread)
        return half, weights * density, short, OffsetDiscs(mean, cov)

    def probability(self, radius: float) -> float:
        """The probability that a trial passes within ``radius`` [m] of the ball."""
        if radius <= 0.0:
            return 0.0
        if self._at_nodes is not None:
            return self._at_nodes.weighted_probability(radius, _HERMITE_WEIGHTS)
        # behind the stop by more than the radius no trial hits; in between it lacks `short`
        total = 0.0
        for piece in (self._legendre_piece(max(-8.0 * self._spread, -self._reach - radius), -self._reach),
                      self._past_stop):
            if piece is None:
                continue
            half, weighted_density, short, discs = piece
            across = np.sqrt(np.maximum(radius * radius - short**2, 0.0))
            total += half * float(np.sum(weighted_density * discs.probability(across)))
        return total

    def radius(self, share: float = 0.95) -> float:
        """The radius [m] within which ``share`` of the trials pass (r95 by default), by Brent's method."""
        from scipy.optimize import brentq

        # a bracket about the miss's root mean square, where r95 is for a Gaussian (1.73-1.96 of it):
        # two evaluations, then Brent's few; widened if a heavy tail puts r95 outside it
        rms = float(np.sqrt(np.sum(_HERMITE_WEIGHTS * (np.sum(self.mean * self.mean, axis=1) + self.short**2
                                                          + np.trace(self.covariance, axis1=1, axis2=2)))))
        if not np.isfinite(rms):
            raise InvalidInputError("the pass's spread is not finite: the prediction diverged")
        if rms == 0.0:
            return 0.0
        low, high = 1.2 * rms, 2.5 * rms
        # a diverged prediction (TALOS' arm feed-forward: 10^19 m along the path) may have no
        # probability near its spread: the bracket then widens until the radius' square overflows
        # (10^154 m, where every trial is inside), an absurd radius that the best motion's objective
        # clamps (at 10^6 times its start's) like a refusal; numpy's warnings on the way are silenced
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(200):
                if self.probability(low) < share:
                    break
                low, high = 0.25 * low, low
            for _ in range(200):
                if self.probability(high) >= share:
                    break
                low, high = high, 4.0 * high
            else:
                raise InvalidInputError("no radius holds the share of the trials: the pass's spread is not finite")
            return float(brentq(lambda r: self.probability(r) - share, low, high, xtol=1e-12 * high, rtol=1e-12))
