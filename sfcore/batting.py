"""The batting average: how many trials hit, with its 95 % Wilson score interval."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .arguments import nonnegative_int, positive_int, real_number
from .exceptions import InvalidInputError


@dataclass(frozen=True, eq=False)
class HitRate:
    """A batting average with its 95 % Wilson score interval.

    Attributes:
        hits: Number of trials that hit.
        trials: Number of trials.
        rate: ``hits / trials``.
        low: Lower end of the confidence interval.
        high: Upper end of the confidence interval.
    """

    hits: int
    trials: int
    rate: float
    low: float
    high: float

    @classmethod
    def from_misses(cls, miss: np.ndarray, radius: float) -> HitRate:
        """The batting average of closest approaches ``miss`` ``(trials,)`` [m] for a hit radius [m]."""
        hits = int(np.sum(miss < radius))
        low, high = wilson_interval(hits, miss.size)
        return cls(hits, int(miss.size), hits / miss.size, low, high)

    def __repr__(self) -> str:
        return (f"HitRate(hits={self.hits}, trials={self.trials}, rate={self.rate:.4f}, "
                f"low={self.low:.4f}, high={self.high:.4f})")

    def __str__(self) -> str:
        return (f"{100 * self.rate:.1f} % ({self.hits}/{self.trials}, 95 % CI "
                f"{100 * self.low:.1f}-{100 * self.high:.1f} %)")

    def format(self) -> str:
        """``100.0 % (50/50, 95 % CI 92.9-100.0 %)``."""
        return str(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: hits, trials, batting_average and its ci95."""
        return {"hits": self.hits, "trials": self.trials, "batting_average": self.rate, "ci95": [self.low, self.high]}


def wilson_interval(hits: int, trials: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % for the default z)."""
    trials = positive_int(trials, "trials")
    hits = nonnegative_int(hits, "hits")
    z = real_number(z, "z", positive=True)
    if hits > trials:
        raise InvalidInputError(f"hits ({hits}) cannot exceed trials ({trials})")
    phat = hits / trials
    denom = 1.0 + z**2 / trials
    centre = (phat + z**2 / (2 * trials)) / denom
    half = z * np.sqrt(phat * (1 - phat) / trials + z**2 / (4 * trials**2)) / denom
    return max(0.0, float(centre - half)), min(1.0, float(centre + half))


@dataclass(frozen=True, eq=False)
class HitRadius:
    """The radius within which a share of the trials pass the ball: ``r95`` for ``share = 0.95``,
    the batting average's dual. Where the error is linear in the noise, it scales with the noise's
    standard deviation, so the ratio of two motions' radii is a property of the motions, whatever
    the noise level (the batting average at one radius saturates at 0 or 100 %).

    Attributes:
        radius: The ``share`` quantile of the trials' closest approaches [m].
        low, high: Its 95 % interval, from the order statistics (distribution-free) [m].
        share: The share of trials that pass within ``radius``.
        trials: How many trials.
    """

    radius: float
    low: float
    high: float
    share: float
    trials: int

    @classmethod
    def from_misses(cls, miss: np.ndarray, share: float = 0.95) -> HitRadius:
        """From each trial's closest approach ``miss``, shape ``(trials,)`` [m]. The interval is
        ``[x_(l), x_(u)]``, the order statistics whose ranks bracket ``share`` x trials with
        95 % binomial probability (Conover's distribution-free quantile interval).
        """
        miss = np.sort(np.asarray(miss, dtype=float))
        if miss.ndim != 1 or miss.size < 2:
            raise InvalidInputError(f"a hit radius needs the misses of at least 2 trials, shape (trials,); "
                                    f"got {miss.shape}")
        share = real_number(share, "share", positive=True)
        if share >= 1.0:
            raise InvalidInputError(f"share should be in (0, 1), got {share}")
        n = miss.size
        low_rank, high_rank = _binomial_quantiles(n, share, (0.025, 0.975))  # ranks bracketing the quantile
        high_rank = min(n - 1, high_rank)
        with np.errstate(invalid="ignore"):  # between two infinite misses (diverged trials) numpy's
            radius = float(np.quantile(miss, share))  # interpolation gives inf - inf: the radius is inf
        return cls(np.inf if np.isnan(radius) else radius, float(miss[max(0, low_rank - 1)]), float(miss[high_rank]),
                   share, n)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly, in millimetres: ``r95_mm`` and ``r95_ci95_mm`` for ``share = 0.95``."""
        name = f"r{100 * self.share:g}"
        return {f"{name}_mm": 1e3 * self.radius, f"{name}_ci95_mm": [1e3 * self.low, 1e3 * self.high]}


def _binomial_quantiles(n: int, p: float, levels: tuple[float, float]) -> tuple[int, int]:
    """The smallest ``k`` with ``P(Binomial(n, p) <= k) >= level``, for each level (scipy.stats'
    ``binom.ppf``, from scipy.special's cumulative binomial, so that a run need not import scipy.stats).
    """
    from scipy.special import bdtr

    cdf = bdtr(np.arange(n + 1), n, p)
    low, high = (int(np.searchsorted(cdf, level - 1e-12 * level, side="left")) for level in levels)
    return low, high
