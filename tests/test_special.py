"""scipy's scalar functions called from compiled code (sfcore.special) are scipy's ufuncs, bit
for bit: the compiled quadrature of sfcore.passing gives the numbers of the numpy code it replaced
only if they are."""

import numba
import numpy as np
from scipy.special import exp2, ndtr

from sfcore import special


@numba.njit
def _both(x, cdf, powers):  # pragma: no cover - compiled
    for i in range(x.size):
        cdf[i] = special.ndtr(x[i], 1)
        powers[i] = special.exp2(x[i], 1)


def test_the_compiled_ndtr_and_exp2_are_scipys_to_the_bit(rng):
    x = np.concatenate([rng.normal(0.0, 3.0, 200_000), rng.normal(0.0, 40.0, 20_000),
                        rng.uniform(-1100.0, 1100.0, 20_000), [0.0, -0.0, np.inf, -np.inf, np.nan, 1e-300, -38.5]])
    cdf, powers = np.empty_like(x), np.empty_like(x)
    _both(x, cdf, powers)
    with np.errstate(over="ignore"):
        assert np.array_equal(cdf, ndtr(x), equal_nan=True)
        assert np.array_equal(powers, exp2(x), equal_nan=True)
