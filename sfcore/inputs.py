"""The input boundary: turn users' arguments into checked arrays, or raise a named error.

Every public function converts its array arguments through these helpers, so that a wrong
shape, a NaN or a non-numeric value is an :class:`~sfcore.exceptions.InvalidInputError` that
names the argument, the expected shape and what was received.
"""

from __future__ import annotations

import numpy as np

from .exceptions import InvalidAxesError, InvalidInputError


def as_vector(x: object, name: str, size: int) -> np.ndarray:
    """Return ``x`` as a finite float vector of shape ``(size,)`` or raise InvalidInputError."""
    arr = np.asarray(x, dtype=float)
    if arr.shape != (size,):
        raise InvalidInputError(f"{name} should have shape ({size},), its shape is {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} has NaN or infinite entries: {arr}")
    return arr


def as_batch(x: object, name: str, size: int) -> np.ndarray:
    """Return ``x`` as a finite float array of shape ``(K, size)`` or raise InvalidInputError."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != size:
        raise InvalidInputError(f"{name} should have shape (K, {size}), its shape is {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInputError(f"{name} has NaN or infinite entries")
    return arr


def parse_axes(axes: str) -> tuple[int, ...]:
    """Indices of the output axes ``axes`` (a non-empty subset of ``"xyz"``)."""
    if not isinstance(axes, str) or not axes:
        raise InvalidAxesError(f"axes should be a non-empty string over 'xyz', got {axes!r}")
    if any(c not in "xyz" for c in axes) or len(set(axes)) != len(axes):
        raise InvalidAxesError(
            f"axes {axes!r} is not a subset of 'xyz' without repeats; use e.g. 'xyz', 'xy' or 'xz'"
        )
    return tuple("xyz".index(c) for c in axes)
