"""Ties broken by order, not by rounding (sfcore.ties, issue 30)."""

import pytest

from sfcore.ties import TIE, first_least, less


def test_scores_within_the_tolerance_tie_and_the_first_wins():
    items = [("a", 0.5), ("b", 0.5 - 1e-15), ("c", 0.5 + 1e-15)]
    assert first_least(items, key=lambda item: (item[1],))[0] == "a"  # min() would take "b"
    assert min(items, key=lambda item: item[1])[0] == "b"


def test_a_clear_winner_wins_and_booleans_compare_exactly():
    assert first_least([("a", 0.5), ("b", 0.4)], key=lambda item: (item[1],))[0] == "b"
    assert less((False, 0.9), (True, 0.1)) and not less((True, 0.1), (False, 0.9))
    assert less((0.5,), (0.5 + 10 * TIE,)) and not less((0.5,), (0.5 + 0.1 * TIE,))


def test_no_items_is_an_error():
    with pytest.raises(ValueError):
        first_least([], key=lambda item: (0.0,))
