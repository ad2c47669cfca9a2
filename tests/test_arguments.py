"""The input boundary (sfcore.arguments): what is converted, what is refused and how it is named."""


import numpy as np
import pytest

from sfcore import InvalidInputError
from sfcore.arguments import (
    as_batch,
    as_real_array,
    as_vector,
    choice,
    nonnegative_int,
    parse_axes,
    per_joint,
    positive_int,
    real_number,
)
from sfcore.exceptions import InvalidAxesError


@pytest.mark.parametrize("bad", ["0.1", [1, [2, 3]], {"a": 1}, [1 + 2j], [True, False], np.array([1, None])])
def test_non_real_arrays_are_refused_by_name(bad):
    with pytest.raises(InvalidInputError, match="q"):
        as_real_array(bad, "q")


def test_vectors_and_batches_have_their_shape_and_are_finite():
    np.testing.assert_array_equal(as_vector([1, 2], "q", 2), [1.0, 2.0])
    assert as_batch([[1, 2], [3, 4]], "q", 2).shape == (2, 2)
    for bad, size in (([1, 2, 3], 2), ([1, np.nan], 2), ([[1, 2]], 2)):
        with pytest.raises(InvalidInputError):
            as_vector(bad, "q", size)
    with pytest.raises(InvalidInputError):
        as_batch([1, 2], "q", 2)


def test_per_joint_broadcasts_a_scalar_and_refuses_negative_variances():
    np.testing.assert_array_equal(per_joint(4.0, "var", 3), [4.0, 4.0, 4.0])
    with pytest.raises(InvalidInputError):
        per_joint([1.0, -1.0], "var", 2)
    with pytest.raises(InvalidInputError):
        per_joint([1.0, 1.0, 1.0], "var", 2)


def test_counts_numbers_and_options():
    assert positive_int(3, "trials") == 3 and nonnegative_int(0, "seed") == 0
    for bad in (0, -1, True, 2.5, "3"):
        with pytest.raises(InvalidInputError, match="trials"):
            positive_int(bad, "trials")
    assert real_number(2, "dt", positive=True) == 2.0
    for bad in (np.nan, 0.0, "1"):
        with pytest.raises(InvalidInputError, match="dt"):
            real_number(bad, "dt", positive=True)
    assert choice("rk4", "integrator", ("euler", "rk4")) == "rk4"
    with pytest.raises(InvalidInputError, match="euler"):
        choice("bogus", "integrator", ("euler", "rk4"))
    assert parse_axes("xz") == (0, 2)
    with pytest.raises(InvalidAxesError):
        parse_axes("xx")


