"""The noise's standard normals, drawn in compiled code: numpy's stream, to the bit, faster.

A noise block is the ``(64, periods, n)`` standard normals of ``numpy.random.default_rng(key)``
(`sfcore.noise.GaussianNoise`). numba's ``Generator.standard_normal`` is a port of numpy's ziggurat
that runs on the generator's own bit generator (PCG64, reached through its ``ctypes`` interface),
so the numbers are numpy's, bit for bit (``tests/test_draws.py`` compares them, and would catch a
numba whose port drifted); what changes is the cost per draw, about a third of numpy's on this
project's VM (``benchmarks/bench_draws.py``, docs/performance.md).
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
