"""The input boundary (sfcore.arguments): what is converted, what is refused and how it is named."""

from pathlib import Path

import numpy as np
import pytest

from sfcore import InvalidInputError
from sfcore.arguments import (
    MAX_STEPS,
    as_batch,
    as_path,
    as_points,
    as_real_array,
    as_vector,
    bounded_duration,
    choice,
    nonnegative_int,
    optional_name,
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




def test_durations_are_bounded_in_control_periods():
    assert bounded_duration(0.3, "hit_time", 1e-3) == 0.3
    assert bounded_duration(1e4, "hit_time", 1e-3) == 1e4  # exactly MAX_STEPS periods
    for bad, message in ((1e308, "at most 1e\\+07"), (1e4 + 1e-3, "control periods"), (0.0, "> 0"),
                         (float("nan"), "finite"), ("x", "number")):
        with pytest.raises(InvalidInputError, match=message):
            bounded_duration(bad, "hit_time", 1e-3)
    assert MAX_STEPS == 10**7


def test_names_paths_and_points():
    assert optional_name(None, "tip") is None and optional_name("tool0", "tip") == "tool0"
    assert as_path("a/b.urdf", "path") == Path("a/b.urdf") and as_path(Path("x"), "path") == Path("x")
    assert as_points([[1.0, 2.0]], "p", 2).shape == (1, 2) and np.isnan(as_points([np.nan, 0.0], "p", 2)).any()
    for call, message in ((lambda: optional_name(np.zeros(2), "tip"), "a name"),
                          (lambda: as_path(b"x.urdf", "path"), "file path"),
                          (lambda: as_path(None, "path"), "file path"),
                          (lambda: as_points(1.0, "p", 2), r"\(\.\.\., 2\)"),
                          (lambda: as_points([1.0, 2.0, 3.0], "p", 2), r"\(\.\.\., 2\)")):
        with pytest.raises(InvalidInputError, match=message):
            call()
