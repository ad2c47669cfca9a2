"""The sign of a direction (sfcore.sign_convention): the largest entry positive, and of two
entries tied in magnitude within rounding, the first, whichever rounding made larger (issue 30)."""

import numpy as np

from sfcore.sign_convention import SIGN_TIE, positive_first, sign_fix


def test_the_largest_entry_is_made_positive():
    u = np.array([[0.2, -0.9, 0.3], [0.6, 0.1, -0.8]]).T  # columns
    assert np.array_equal(sign_fix(u), [-1.0, -1.0])
    assert np.array_equal(positive_first(np.array([0.2, -0.9, 0.3])), [-0.2, 0.9, -0.3])


def test_two_entries_tied_within_rounding_give_the_first_the_plus_sign_whichever_is_larger():
    """At 45 degrees the two entries differ in the last bit, and which one is larger depends on the
    BLAS kernel; a plain argmax then flips the direction. The rule takes the first of the tied."""
    r = np.sqrt(0.5)
    for u in (np.array([r, -r * (1 + 1e-15)]), np.array([r * (1 + 1e-15), -r]),
              np.array([-r, r * (1 + 1e-15)]), np.array([-r * (1 + 1e-15), r])):
        assert positive_first(u)[0] > 0
        assert sign_fix(u[:, None])[0] * u[0] > 0


def test_entries_apart_by_more_than_the_tie_are_not_tied():
    u = np.array([0.5, -0.5 * (1 + 10 * SIGN_TIE)])
    assert positive_first(u)[1] > 0 and sign_fix(u[:, None])[0] == -1.0
