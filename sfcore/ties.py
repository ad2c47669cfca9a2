"""Choices among candidates that rounding cannot flip (issue 30): two scores closer than a
tolerance tie, and a tie goes to the candidate that came first in the search's fixed order, not to
whichever the last bit of a BLAS kernel favoured.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

T = TypeVar("T")

#: Scores closer than this (relative, at least absolute) tie.
TIE = 1e-9


def less(a: Sequence[float | bool], b: Sequence[float | bool], tolerance: float = TIE) -> bool:
    """``a < b`` lexicographically, with entries closer than ``tolerance`` (relative to their size,
    at least absolute) counted as equal; booleans compare exactly.
    """
    for x, y in zip(a, b, strict=True):
        if isinstance(x, bool) or isinstance(y, bool):
            if x != y:
                return bool(x < y)
            continue
        if abs(float(x) - float(y)) > tolerance * max(1.0, abs(float(x)), abs(float(y))):
            return float(x) < float(y)
    return False


def first_least(items: Iterable[T], key: Callable[[T], Sequence[float | bool]], tolerance: float = TIE) -> T:
    """The first item of ``items`` whose ``key`` no later item beats by more than ``tolerance``
    (`less`); raises ValueError when there are none.
    """
    best: T | None = None
    best_key: Sequence[float | bool] = ()
    found = False
    for item in items:
        k = key(item)
        if not found or less(k, best_key, tolerance):
            best, best_key, found = item, k, True
    if not found:
        raise ValueError("first_least() of no items")
    return best  # type: ignore[return-value]
