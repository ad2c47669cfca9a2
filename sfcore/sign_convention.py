"""The sign of a direction: a singular or eigen vector is defined up to its sign, and sfcore makes
its largest entry positive. Two entries can be equal in magnitude (a direction at 45 degrees), and
then rounding, which differs between BLAS kernels, decides which one is the largest; the rule here
takes the first of the entries tied within `SIGN_TIE`, so that no machine flips a direction.
"""

from __future__ import annotations

import numba
import numpy as np

#: Entries within this share of a direction's largest magnitude tie for deciding its sign: the first
#: of them is made positive, so that rounding (which can reorder two equal entries) never flips it.
SIGN_TIE = 1e-9


def sign_fix(u: np.ndarray) -> np.ndarray:
    """+1 or -1 per column so that each column's largest-magnitude entry (the first of those tied
    within `SIGN_TIE`) is positive.
    """
    magnitude = np.abs(u)
    first = np.argmax(magnitude >= (1.0 - SIGN_TIE) * magnitude.max(axis=-2, keepdims=True), axis=-2)
    picked = np.take_along_axis(u, first[..., None, :], axis=-2)[..., 0, :]
    return np.where(picked < 0.0, -1.0, 1.0)


@numba.njit(cache=True, nogil=True)
def positive_first(u: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """``u`` or ``-u``: the first entry tied (`SIGN_TIE`) with the largest magnitude made positive."""
    top = np.max(np.abs(u))
    for i in range(u.size):
        if abs(u[i]) >= (1.0 - SIGN_TIE) * top:
            return u if u[i] > 0 else -u
    return u
