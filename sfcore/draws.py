"""The noise's standard normals, drawn in compiled code: numpy's stream, to the bit, faster.

A noise block is the ``(64, periods, n)`` standard normals of ``numpy.random.default_rng(key)``
(`sfcore.noise.GaussianNoise`). numba compiles ``Generator.standard_normal`` from numpy's own
ziggurat on the generator's own bit generator (PCG64, reached through its ``ctypes`` interface),
so the numbers are numpy's, bit for bit (``tests/test_draws.py`` compares them); what changes is
the cost per draw: measured 2.7 ns against numpy's 9.2 on this project's VM (numpy's fill pays a
call through its generic distribution wrapper per draw), about 40 ns of a UR5 trial-step's 250-350.
The stream is trial-major (a trial's whole horizon before the next trial's), so a block whose last
trials are not needed stops drawing after the last one that is: the same numbers, fewer of them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numba
import numpy as np

#: Trials per noise stream (`sfcore.noise.GaussianNoise.BLOCK`).
BLOCK = 64


@numba.njit(cache=True, nogil=True)
def _fill_standard_normal(rng: np.random.Generator, out: np.ndarray) -> None:  # pragma: no cover - compiled
    """``out`` (C-contiguous) filled in order with ``rng``'s standard normals."""
    flat = out.reshape(-1)
    for i in range(flat.size):
        flat[i] = rng.standard_normal()


def block_draws(key: Sequence[int], periods: int, n: int, rows: int = BLOCK) -> np.ndarray:
    """The first ``rows`` trials of the noise block of ``key``: ``(rows, periods, n)`` standard
    normals, equal to ``numpy.random.default_rng(key).standard_normal((64, periods, n))[:rows]``.

    The draws release the GIL, so blocks drawn on several threads run in parallel.
    """
    out = np.empty((rows, periods, n))
    if out.size:
        _fill_standard_normal(np.random.default_rng(list(key)), out)
    return out
