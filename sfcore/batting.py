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
