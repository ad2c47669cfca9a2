"""The lane tuples (sfcore.lanes): each helper is its scalar operation on every lane, bit for bit,
and a `packed` kernel's compilation leaves numba's setting as it found it."""

import numba
import numpy as np

from sfcore import lanes


@lanes.packed
@numba.njit
def _all_ops(x, y, out):  # pragma: no cover - compiled
    a, b = lanes.load(x, 0), lanes.load(y, 0)
    lanes.store(out, 0, lanes.add(a, b))
    lanes.store(out, 1, lanes.sub(a, b))
    lanes.store(out, 2, lanes.mul(a, b))
    lanes.store(out, 3, lanes.div(a, b))
    lanes.store(out, 4, lanes.neg(a))
    lanes.store(out, 5, lanes.scale(3.0, a))
    lanes.store(out, 6, lanes.splat(x[0, 3]))


def test_each_helper_is_its_operation_lane_by_lane(rng):
    x, y = rng.normal(size=(1, lanes.LANES)), rng.normal(size=(1, lanes.LANES))
    out = np.empty((7, lanes.LANES))
    before = numba.config.SLP_VECTORIZE
    _all_ops(x, y, out)  # compiled with the SLP vectoriser on, then the setting restored
    assert numba.config.SLP_VECTORIZE == before
    a, b = x[0], y[0]
    expected = [a + b, a - b, a * b, a / b, -a, 3.0 * a, np.full(lanes.LANES, a[3])]
    for row, value in zip(out, expected):
        np.testing.assert_array_equal(row, value)
